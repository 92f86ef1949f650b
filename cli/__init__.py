"""The ``approach-rl`` command line: one small module per subcommand, no stage logic here."""
