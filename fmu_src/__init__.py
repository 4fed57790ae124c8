"""The FMU layer: pythonfmu slaves over controller/ and plant/, and the build that packs them.

:func:`fmu_src.build.build` writes WMRController.fmu, WMRPlant.fmu and WMRSystem.ssp.
docs/fmu.md describes the variables and the decisions behind them.
"""
