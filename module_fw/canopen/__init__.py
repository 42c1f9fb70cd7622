"""The module as a CANopen device (CiA 301), one file per protocol object, as CANopenNode keeps them.

- :mod:`module_fw.canopen.objects`  the object dictionary's entries and value codes, by name
- :mod:`module_fw.canopen.limits`   the EDS's value limits, enforced on SDO download
- :mod:`module_fw.canopen.emcy`     emergency messages, error register and pre-defined error field
- :mod:`module_fw.canopen.storage`  store and restore of the parameters (0x1010, 0x1011)
- :mod:`module_fw.canopen.nmt`      NMT: boot-up, reset node and reset communication, the state
- :mod:`module_fw.canopen.device`   the device: the dictionary wrapped round the running ECU
"""
