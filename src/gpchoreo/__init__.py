"""gpchoreo: automatic MikuMikuDance choreography after Fukayama & Goto (ACE 2014)."""

__version__ = "0.1.0"
