"""The `cbgraph` command: one module per subcommand, listed in `cbgraph.cli.main.COMMANDS`."""
