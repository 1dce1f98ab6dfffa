"""Validation cases: runs compared with published data, printing their errors."""
