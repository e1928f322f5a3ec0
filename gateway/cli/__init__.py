"""The command line: `python -m gateway` (or `imuscope`) and its subcommands `filter`, `export`, `calibrate`, `flash`."""
