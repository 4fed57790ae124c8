"""Co-simulation of the controller and plant: scenarios, runners, results, metrics, CLI."""
