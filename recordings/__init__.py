"""Recorder, replay and offline analysis of sessions (MCAP in and out)."""
