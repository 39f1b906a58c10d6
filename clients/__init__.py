"""Python clients of the ScanCloud REST API and of the A-scan stream."""
