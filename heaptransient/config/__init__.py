"""The scene: its sections, validation with messages that name the field, ``key=value`` overrides."""
