"""scenarios: the four thesis tasks, demonstrations, the evaluation protocol and the CLI."""
