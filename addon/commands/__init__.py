"""The commands of `python -m addon` that are the product: render, compare, mesh, preview (the
headless side a farm or a script drives). Each module gives `add_parser(sub)`, which adds its
subcommand and returns it, and `run(args) -> int`; addon/__main__.py lists them. The benchmark
and the other measurements are addon/studies/commands/, in the same form."""
