"""Hand–eye calibration of ``[camera.mount]`` from the hole itself (``fvs-rsi calibrate``)."""
