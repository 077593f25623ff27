"""Test oracles: plain NumPy implementations that the compiled paths are checked against.

Not imported by :mod:`mocaptensor`; ``import mocaptensor.testing.reference`` when you want it.
(``mocaptensor.testing.reference`` still resolves to it, lazily, for code written before it moved.)
"""
