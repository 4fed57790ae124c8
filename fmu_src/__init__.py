"""The FMU layer: the runtimes that turn controller/ and plant/ into FMUs, and the build that writes them.

``build`` writes WMRController.fmu, WMRPlant.fmu and WMRSystem.ssp; ``description`` generates
the modelDescription.xml content from the parameter and signal tables; ``ssp`` writes the SSP;
``docs`` prints the variable tables of docs/fmu.md. Each runtime is one folder: ``python/``
(pythonfmu adapters). May import: ``controller``, ``plant``, pythonfmu.
"""
