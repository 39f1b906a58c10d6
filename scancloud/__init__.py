"""ScanCloud science core: GPR physics, signal processing and ScanCloud analysis."""

__version__ = "0.1.0"
