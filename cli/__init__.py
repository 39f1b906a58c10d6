"""The ``scancloud`` command line."""
