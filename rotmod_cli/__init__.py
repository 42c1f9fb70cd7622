"""The ``rotmod`` command line: a thin layer over rotmod, module_fw and host_stack."""
