"""The `birod` subcommands that belong to no driver's room: solve, accuracy, validate and new
(sweep, atlas and design have their own command modules). cli.py imports the chosen one only
(cli_commands.COMMANDS)."""
