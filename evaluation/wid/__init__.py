"""The WID dataset (real wheel-mounted IMUs with a GNSS-RTK reference) through the product.

- :mod:`evaluation.wid.reader`     the dataset's IMU and GNSS files
- :mod:`evaluation.wid.reference`  its GNSS-RTK on the wheel's clock: clocks, start, window, scoring
- :mod:`evaluation.wid.run`        a wheel, or every wheel of a trial, through module and host
"""
