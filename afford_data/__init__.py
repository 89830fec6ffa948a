"""afford-data core: message contract, MCAP writer and salvage reader, bag reader, tables, splits."""

__version__ = "0.1.0"
