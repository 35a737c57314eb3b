"""A system description to a checked, resolved system; never runs an FMU."""
