"""Wire and API contracts of ScanCloud: the A-scan frame codec, Zenoh keys, REST bodies."""
