"""Built-in sweep files, loaded by name with :func:`cosim.sweep.load_spec`."""
