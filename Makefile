# IXI Motion Studio. The README's two commands: `make studio` and `make test`.
# Each sets up .venv from nothing (Python >= 3.11) before it runs.

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
# The stamp is newer than pyproject.toml once the project and its test extras are installed.
STAMP := $(VENV)/.installed

SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)

.PHONY: studio test lint typecheck pytest bench figures clean

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "IXI Motion Studio needs Python >= 3.11; set PYTHON=python3.11 (or newer)")'
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,distributed,docs]'
	# The repository's root on the venv's path: benchmarks/ and scripts/ import the tests' support
	# code (tests/support/: the headless client, chromium's flags), which is not installed.
	$(BIN)/python -c 'import os, sysconfig; open(os.path.join(sysconfig.get_path("purelib"), "ixi-studio-dev.pth"), "w").write(os.getcwd() + "\n")'
	touch $(STAMP)

# Debian's packages that the tests and the firmware need, each as PATH-THAT-SHOWS-IT:PACKAGE:
# chromium drives the browser tests (Playwright, never `playwright install`); gcc and g++ compile
# the exported IK header (C99 and C++11) and the firmware's host library, and clang checks the
# firmware core is warning-free for it too (tests/firmware/test_build.py); the ARM toolchain with
# newlib and QEMU build the firmware's Cortex-M3 images and run the emulated one
# (tests/firmware/). The missing ones are installed in one apt-get run.
DEBIAN_PACKAGES := \
	/usr/bin/chromium:chromium \
	/usr/bin/gcc:gcc \
	/usr/bin/g++:g++ \
	/usr/bin/clang:clang \
	/usr/bin/arm-none-eabi-gcc:gcc-arm-none-eabi \
	/usr/lib/arm-none-eabi/newlib/thumb/v7-m/nofp/libc.a:libnewlib-arm-none-eabi \
	/usr/bin/qemu-system-arm:qemu-system-arm
APT_INSTALL := $(SUDO) apt-get install -y -q

.PHONY: debian-packages
debian-packages:
	@missing=""; for entry in $(DEBIAN_PACKAGES); do \
		test -e "$${entry%%:*}" || missing="$$missing $${entry##*:}"; done; \
	if [ -n "$$missing" ]; then \
		echo "Installing Debian's$$missing"; \
		$(APT_INSTALL) $$missing || ($(SUDO) apt-get update -q && $(APT_INSTALL) $$missing); \
	fi

## studio: set up and start the studio (API, landing page, editor) on the embedded robot twin,
## which runs the C firmware core: gcc installed if missing, the core's host library built.
# Of Debian's packages (DEBIAN_PACKAGES' form), only what the studio needs: gcc, for the host
# library (firmware/build/libixi_firmware.so) that the twin loads.
STUDIO_PACKAGES := /usr/bin/gcc:gcc

.PHONY: studio-packages
studio-packages:
	@$(MAKE) --no-print-directory debian-packages DEBIAN_PACKAGES='$(STUDIO_PACKAGES)'

studio: $(STAMP) studio-packages
	$(MAKE) -C firmware host
	$(BIN)/ixi-studio serve

## test: lint, format check, type check and the test suite.
test: lint typecheck pytest

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

typecheck: $(STAMP)
	$(BIN)/mypy

# Two worker processes, a test file each at a time (module fixtures are built once); then the
# tests marked `solo`, alone on the machine.
pytest: $(STAMP) debian-packages
	$(BIN)/pytest -n 2 --dist loadfile -m "not solo" --durations=30
	$(BIN)/pytest -m solo

## firmware: build the firmware (docs/firmware.md): the host library, the emulated Cortex-M3's
## image and the MBED LPC1768's (ELF and .bin), and print the LPC1768's flash and RAM.
.PHONY: firmware
firmware: debian-packages
	$(MAKE) -C firmware host m3 lpc1768

## bench: the speed figures of docs/performance.md.
# The peer of the one-pose figures (Reachy Mini's Rust kinematics) is installed here only: the
# tests never need it, and bench_single_pose.py shows ours alone without it.
bench: $(STAMP)
	$(BIN)/python -m pip install --quiet reachy-mini-rust-kinematics==1.0.3
	$(BIN)/python benchmarks/bench_kinematics.py
	$(BIN)/python benchmarks/bench_single_pose.py
	$(BIN)/python benchmarks/bench_workspace.py
	$(BIN)/python benchmarks/bench_review.py
	$(BIN)/python benchmarks/bench_editor.py
	$(BIN)/python benchmarks/bench_curves.py
	$(BIN)/python benchmarks/bench_api.py
	$(BIN)/python benchmarks/bench_link.py
	$(BIN)/python benchmarks/bench_pull_inside.py
	$(BIN)/python benchmarks/bench_tempo.py

## figures: redraw the figures of docs/.
figures: $(STAMP)
	$(BIN)/python scripts/draw_conventions.py

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache *.egg-info
