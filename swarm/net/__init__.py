"""The wire: key space, message schemas, clock, Zenoh sessions and receive-side bookkeeping."""
