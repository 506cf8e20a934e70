"""Trackers: detectors, trackers, and their scoring on videos."""
