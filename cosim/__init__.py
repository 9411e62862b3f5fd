"""frictioncosim master: systems as data, an fmpy execution, coupling algorithms, reports."""
