"""The pythonfmu runtime: the slave adapters that :mod:`..build` bundles into each FMU.

These modules are not imported from here: the build copies them, with the library they
adapt, into the FMU's resources under a private package name, and their relative imports
resolve inside that bundle (``from . import make_controller`` is the bundled controller).
"""
