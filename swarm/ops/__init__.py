"""Operations: router, launcher/supervisor, compose generation, wire monitor, recording."""
