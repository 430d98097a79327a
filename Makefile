# Fast SDF Preview. `make demo` and `make test` are all a fresh machine with Python 3.11 needs.
PYTHON ?= $(shell command -v python3.11 2>/dev/null || command -v python3)
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
export PIP_DISABLE_PIP_VERSION_CHECK := 1

BLENDER_EXT = $(VENV)/lib/python3.11/site-packages/bpy/5.0/scripts/addons_core/bl_pkg/cli/blender_ext.py
VERSION := $(shell sed -n 's/^version = "\(.*\)"/\1/p' blender_manifest.toml)
WHEEL_PLATFORMS := --platform manylinux_2_28_x86_64 --platform manylinux2014_x86_64 --platform manylinux_2_17_x86_64
PIP_WHEELS = $(PY) -m pip download --quiet --no-deps --only-binary=:all: --implementation cp -d wheels -r requirements-extension.txt

.PHONY: venv demo test test-fast test-random bench stress extension matrix matrix-venvs clean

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

# a quick tier (about 500 tests, 40 s on 2 cores): the core, the command line without Blender and the fuzz tests; the
# GL-backed ones among them run on llvmpipe like the rest (make test runs everything)
test-fast: venv
	$(PY) -m pytest tests/core tests/cli tests/fuzz

# the property tests with new random examples each run (failures are kept in .hypothesis/);
# `make test` and CI run the same derandomised examples every time
test-random: venv
	HYPOTHESIS_PROFILE=random $(PY) -m pytest tests/core tests/gpu tests/fuzz

# the README's benchmark (about 25 minutes on 2 CPU cores with llvmpipe): at 960x540, every method at 1
# sample per pixel, the published methods with and without culling, the shipped one's variants and the
# paper's ablation; the main methods at 4 samples; at 480x270 the main methods at 1 and 4 samples; every
# frame also against its converged image; then the tables, plots and README sections from all three
BENCH_SPP1 := sphere enhanced relaxed relaxed:cull=true ipr ipr:cull=true skipping skipping:cull=true oracle \
              skipping:head_start=paper skipping:full_trace=sphere skipping:bounds=true skipping:lowres_factor=8 \
              skipping:shadow_prepass=on
BENCH_MAIN := sphere relaxed ipr skipping
bench: venv
	$(PY) -m addon bench --methods $(BENCH_SPP1) --ablation --spp 1 --shadows off on --size 960x540 \
	  --repeats 3 --warmup 0 --overwrite --out docs/bench
	$(PY) -m addon bench --methods $(BENCH_MAIN) --spp 4 --shadows off on --size 960x540 \
	  --repeats 3 --warmup 0 --overwrite --out docs/bench-spp4 --converged-cache docs/bench/converged
	$(PY) -m addon bench --methods $(BENCH_MAIN) --spp 1 4 --shadows off on --size 480x270 \
	  --repeats 3 --warmup 0 --overwrite --out docs/bench-480
	$(PY) -m addon bench --tables-from docs/bench/results.json docs/bench-spp4/results.json \
	  docs/bench-480/results.json --out docs/bench --readme README.md docs/benchmark.md
	$(PY) -m addon bench --grids --out docs/grid_costs.md

stress: venv
	$(PY) -m addon stress --out out/stress

# the installable zips, one per platform (linux-x64, windows-x64, macos-arm64), each with the wheels
# that platform needs bundled (no network at install time) and only what the extension imports
extension: venv
	@mkdir -p wheels dist
	@for py in 3.11 3.13; do \
	  $(PIP_WHEELS) --python-version $$py $(WHEEL_PLATFORMS) && \
	  $(PIP_WHEELS) --python-version $$py --platform win_amd64 && \
	  $(PIP_WHEELS) --python-version $$py --platform macosx_11_0_arm64 || exit 1; \
	done
	@missing=$$(sed -n 's|^ *"\./\(wheels/[^"]*\)",|\1|p' blender_manifest.toml | while read w; do test -f "$$w" || echo "$$w"; done); \
	  if [ -n "$$missing" ]; then echo "wheels listed in blender_manifest.toml but not fetched: $$missing"; exit 1; fi
	@rm -f dist/fast_sdf_preview-*.zip
	$(PY) $(BLENDER_EXT) build --source-dir . --output-dir dist --split-platforms
	@for z in dist/fast_sdf_preview-$(VERSION)-*.zip; do $(PY) $(BLENDER_EXT) validate $$z || exit 1; done

# the Blender tier of the tests (tests/blender: the add-on from the source tree, and the built zip
# installed into a Blender with nothing else) in a bare bpy of every supported line: 4.2 LTS, 4.5 LTS
# and 5.0 on Python 3.11, the newest release (5.3) on Python 3.13 (pyenv's, or set PYTHON313=)
PYTHON313 ?= $(shell for p in $$(command -v python3.13) $$HOME/.pyenv/versions/3.13*/bin/python3.13; do \
  $$p -c 'import sys' 2>/dev/null && echo $$p && break; done)
MATRIX := 4.2.23:$(PYTHON) 4.5.17:$(PYTHON) 5.0.1:$(PYTHON) 5.3.1:$(PYTHON313)
matrix-venvs:
	@for spec in $(MATRIX); do \
	  v=$${spec%%:*}; py=$${spec#*:}; env=.venv-matrix/bpy-$$v; \
	  test -n "$$py" || { echo "no Python for bpy $$v (Python 3.13 is needed for 5.3: set PYTHON313=)"; exit 2; }; \
	  test -f $$env/.installed && continue; \
	  echo "bpy $$v with $$py"; \
	  $$py -m venv $$env && $$env/bin/python -m pip install --quiet bpy==$$v -r requirements-matrix.txt \
	    && touch $$env/.installed || exit 1; \
	done

matrix: venv matrix-venvs extension
	@for spec in $(MATRIX); do \
	  v=$${spec%%:*}; echo "== Blender $$v"; \
	  .venv-matrix/bpy-$$v/bin/python -m pytest tests/blender || exit 1; \
	done

clean:
	rm -rf out dist build .pytest_cache
