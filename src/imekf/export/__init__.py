"""The EKF exported as C for a drive's microcontroller (``imekf export-c``).

:mod:`.c_code` writes the C from the project's own model constants and
settings; :mod:`.toolchain` compiles it (host gcc, arm-none-eabi-gcc) and
measures stack and code size; :mod:`.flops` counts the floating-point
operations per step of the Python kernel and of the C; :mod:`.emulate` counts
the instructions of a step on an emulated Cortex-M4 (``unicorn``).
"""
