"""Steps a resolved system: the FMI 2.0/3.0 slaves, the plan, initialisation, the loop."""
