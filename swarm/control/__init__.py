"""Control mathematics: pure, no I/O, no clock, no Zenoh (docs/MATH.md)."""
