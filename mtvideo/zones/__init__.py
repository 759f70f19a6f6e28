"""Counting lines and zones on the ground, in metres: who crossed which line in which direction,
how long people stayed in each zone and how full it was (``--zones FILE``, docs/zones.md).

:mod:`~mtvideo.zones.model` reads and checks the zones file; :mod:`~mtvideo.zones.ground` maps
its pixel shapes to the ground through the run's camera; :mod:`~mtvideo.zones.paths` gives each
track's smoothed path (the per-person table's) with short gaps bridged;
:mod:`~mtvideo.zones.counting` decides crossings, visits and occupancy on those paths with
hysteresis; :mod:`~mtvideo.zones.tables` lays them out as the output tables.
"""
