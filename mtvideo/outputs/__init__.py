"""The outputs stage."""
