"""Configuration: scenario files, camera set-ups, generated formations."""
