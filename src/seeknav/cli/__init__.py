"""The ``seeknav`` command line: one module per subcommand, all thin over the library."""
