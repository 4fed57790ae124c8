"""Built-in scenario files (TOML, and the CSV paths they use), loaded by name with :func:`cosim.config.scenario.load`."""
