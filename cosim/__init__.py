"""Co-simulation of the controller and plant FMUs: the tool around the two libraries.

Subpackages, and what each may import (imports flow one way; docs/architecture.md)::

    commands/  the CLI, one module per subcommand        -> linear, sweep, engine, records, config, fmu_src
    linear/    linear analysis with python-control       -> engine, config, controller, plant
    sweep/     parameter sweeps on Dask                  -> engine, records, config, controller, plant
    engine/    FMI master, FMU/SSP files, libcosim,      -> fmu_src, controller, plant
               the in-process reference loop
    records/   results.csv, metrics, figures             -> (numpy, matplotlib only)
    config/    scenario files and packaged built-ins     -> controller, plant (parameter tables)

``scenarios/`` and ``sweeps/`` hold the built-in TOML files (data, shipped in the wheel).
"""
