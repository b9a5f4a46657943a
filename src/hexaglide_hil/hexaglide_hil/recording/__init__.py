"""Recorder, bag I/O, reindex, replay and report."""
