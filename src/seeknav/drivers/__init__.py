"""Hardware drivers: the Hokuyo URG-04LX over SCIP 2.0 and an emulator that speaks it on a pty.

:mod:`seeknav.drivers.scip` is the protocol as pure functions; :mod:`seeknav.drivers.urg` the
driver over pyserial (the ``hardware`` extra); :mod:`seeknav.drivers.emulator` the emulator.
Import the module you need; this package imports nothing heavy.
"""
