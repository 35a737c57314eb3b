"""SSP 1.0: reading an SSD into a system mapping (:mod:`.read`) and writing a
resolved system as an SSP archive (:mod:`.write`), kept apart (docs/interop.md)."""
