"""Offline analysis of recordings: the noise report (Allan deviation, PSD) of a sensor lying still."""
