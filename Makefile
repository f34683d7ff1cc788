# Two entry points: `make demo` and `make test`. Each bootstraps .venv on its own.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup demo test lint docs bench fuzz install-test clean ros test-ros ros-demo browser

$(STAMP): pyproject.toml
	@command -v $(PYTHON) >/dev/null || { echo "error: $(PYTHON) not found"; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade "pip>=23" "setuptools>=77,<81" wheel
	$(BIN)/python -m pip install --quiet -e '.[pose,mesh,video,dev,bags,batch,docs,ros2,live]'
	touch $(STAMP)

setup: $(STAMP)

demo: $(STAMP)
	$(BIN)/withme demo --out demo-out

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks docs
	$(BIN)/mypy

# Debian's chromium and chromedriver, for the tests in a real browser (tests/browser.py);
# where they are missing and cannot be installed (not root, no apt-get) those tests skip
browser:
	@if command -v chromium >/dev/null && command -v chromedriver >/dev/null; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	  apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium chromium-driver; \
	else echo "browser: chromium or chromedriver missing and not root: the browser tests skip"; fi

test: lint docs browser
	$(BIN)/pytest -q
	$(MAKE) --no-print-directory test-ros

# the documentation site (docs/*.md, the API from the docstrings, the command reference from
# the parsers) into docs/_build/html; a warning is an error
docs: $(STAMP)
	$(BIN)/sphinx-build -q -W --keep-going -b html docs docs/_build/html

# ROS 1 Noetic from Debian's packages, and a venv of Debian's python3 that sees them
ROS_VENV := .venv-ros
ros:
	sh tools/ros_setup.sh $(ROS_VENV)

# the demo on ROS: the built-in demo video as a camera, and withme's node on it
ros-demo: ros
	PATH="$(CURDIR)/$(ROS_VENV)/bin:$$PATH" ROS_PACKAGE_PATH="$(CURDIR)/examples/ros" \
	  roslaunch withme_ros demo.launch

# the tests that need rospy and a rosmaster, in the ROS venv; skipped (with the reason) where
# the Debian packages are missing and cannot be installed (no apt-get, not root)
test-ros:
	@sh tools/ros_setup.sh --or-skip $(ROS_VENV) || { rc=$$?; [ $$rc -eq 3 ] && exit 0; exit $$rc; }
	$(ROS_VENV)/bin/pytest -q -m ros

# the built wheel into a fresh venv with plain pip: pip check, withme demo, withme pose;
# the venv of another interpreter: make install-test PYTHON=/path/to/python3.X
install-test: $(STAMP)
	WITHME_INSTALL_TEST=1 WITHME_INSTALL_PYTHON="$(PYTHON)" $(BIN)/pytest -q tests/test_install.py

# the fuzz suite at 20 times its `make test` size, on a new random seed (printed; rerun a
# finding with WITHME_FUZZ_SEED=<seed> make fuzz)
fuzz: $(STAMP)
	WITHME_FUZZ_SEED=$${WITHME_FUZZ_SEED:-random} WITHME_FUZZ_SCALE=$${WITHME_FUZZ_SCALE:-20} \
		$(BIN)/pytest -q tests/fuzz

bench: $(STAMP)
	$(BIN)/python benchmarks/analysis.py

clean:
	rm -rf $(VENV) $(ROS_VENV) demo-out docs/_build docs/_api docs/_generated .pytest_cache .mypy_cache .ruff_cache
