"""suspension: vehicle active suspension driven by electro-hydrostatic actuators."""

__version__ = "0.1.0"
