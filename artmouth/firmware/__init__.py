"""The 25 kHz controller as firmware: build, host library, wire codec, QEMU processor-in-the-loop.

- :mod:`artmouth.firmware.build`: runs ``make`` in ``firmware/``, finds the toolchain;
- :mod:`artmouth.firmware.hostlib`: the firmware's law/safety/protocol sources as a host
  shared library (ctypes), for equality tests against the numba reference;
- :mod:`artmouth.firmware.wire`: the wire protocol codec (``docs/wire-protocol.md``);
- :mod:`artmouth.firmware.qemu`: a QEMU mps2-an500 process running the PIL firmware;
- :mod:`artmouth.firmware.pil`: the lockstep driver (one frame per control period).

See ``firmware/README.md``.
"""
