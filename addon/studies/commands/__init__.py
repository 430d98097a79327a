"""The studies' commands of `python -m addon` (bench, profile, micro, latency, stress, gallery,
demo): each module gives `add_parser(sub)` and `run(args) -> int`, as addon/commands/ does."""
