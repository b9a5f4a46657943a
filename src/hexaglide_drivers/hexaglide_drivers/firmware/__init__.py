"""Firmware of one mock CiA 402 drive, split by the state each part owns (docs/drivers.md, "Mock drives"):

* :mod:`.objects` — the object dictionary of the drive's EDS/DCF, the parameter cache and the SDO access rules;
* :mod:`.rules` — the values the firmware accepts in the objects it owns (modes, homing, option codes, SYNC COB-ID);
* :mod:`.units` — the drive's user units against metres (factor group / feed constant chain);
* :mod:`.pdo` — CiA 301 validation of every PDO configuration write and the PDO channels built from it;
* :mod:`.state_machine` — the CiA 402 device state machine, walked from the tables in :mod:`..cia402`
  (quick stop 0x605A, fault reaction 0x605E, abort connection 0x6007);
* :mod:`.comm` — NMT, heartbeat producer / consumer, node and life guarding, SYNC window, EMCY and the error
  register;
* :mod:`.motion` — the interpolator and the stop ramps that make the servo reference of the six axes;
* :mod:`.drive` — :class:`DriveFirmware`, one drive assembled from those parts.

:class:`hexaglide_drivers.mock_drives.MockDriveSet` runs six of them on one bus with the shared slider plant.
"""
