"""What runs a scenario: the fmpy-based FMI master, FMU and SSP file handling, libcosim, in process.

``master`` co-simulates FMUs (Gauss-Seidel or Jacobi); ``files`` checks and extracts FMU and
SSP files; ``wiring`` checks a system's connections before t = 0; ``libcosim`` runs the SSP in
libcosim; ``inprocess`` is the reference loop over the libraries; ``runners`` picks an engine
and builds the FMUs when missing or stale; ``errors`` holds what a run can fail with.

May import: fmpy, libcosimpy, ``fmu_src`` (to build), ``controller``, ``plant``. Not
``commands``, ``linear`` or ``sweep``.
"""
