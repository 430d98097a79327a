# Fast SDF Preview. `make demo` and `make test` are all a fresh machine with Python 3.11 needs.
PYTHON ?= $(shell command -v python3.11 2>/dev/null || command -v python3)
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
export PIP_DISABLE_PIP_VERSION_CHECK := 1

.PHONY: venv demo test bench stress extension clean

venv: $(STAMP)

$(STAMP): requirements.txt
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info[:2] == (3, 11) else "Python 3.11 is needed (bpy 5.0.1 is built for it); set PYTHON=/path/to/python3.11")'
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet -r requirements.txt
	@touch $(STAMP)

demo: venv
	$(PY) -m addon demo --preset primitives --out-dir out

test: venv
	$(PY) -m pytest

bench: venv
	$(PY) -m addon bench --out out/bench

stress: venv
	$(PY) -m addon stress --out out/stress

clean:
	rm -rf out dist build .pytest_cache
