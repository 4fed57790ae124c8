"""Results of a run: results.csv (``csv_file``), the metrics of summary.json (``metrics``), figures (``plots``).

May import: numpy, matplotlib and the standard library; nothing else of this project, so any
engine's rows can be written, summarised and plotted the same way.
"""
