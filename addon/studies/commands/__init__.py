"""The studies' commands of `python -m addon`: the benchmark and its kin (bench, profile, micro,
latency, stress, gallery, demo) and one per one-page measurement (bake-bench, frames-bench,
filtering, ...). Each module gives `add_parser(sub)` and `run(args) -> int`, as addon/commands/
does, and its command is the module's name with `-` for `_`; common.py is what they share."""
