"""Scenario files: TOML parsing and validation against the parameter tables, and the packaged built-ins.

May import: ``controller.parameters``, ``plant.parameters`` and the standard library.
"""
