# auv-ftc: two commands do everything on a fresh machine.
#   make run   - the paper scenario over the ROS 2 node graph (four processes, lock-step):
#                metrics, time series, Figures 1-7 in results/paper
#   make test  - every test (installs Debian's chromium first when it is missing: the scorecard's
#                page is tested in a real browser)
#   make docker-test - the pip image built and the graph of containers driven (test/docker/);
#                skips with one line where no Docker engine can run
# Both create .venv/ first when it is missing (make setup).

PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
PKGS := src/auv_msgs_py src/auv_plant_sim src/auv_ftc_ros
OUT ?= results/paper

.PHONY: setup browser run test docker-test lint bench clean

setup: $(STAMP)

$(STAMP): requirements.txt constraints.txt $(foreach p,$(PKGS),$(p)/setup.py)
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r requirements.txt -c constraints.txt
	$(PY) -m pip install --quiet --no-deps $(foreach p,$(PKGS),-e $(p))
	touch $@

run: setup
	rm -rf $(OUT)
	$(VENV)/bin/auv-ftc sil --scenario paper --out $(OUT) --compare

# Debian's chromium for the browser test (test/test_scorecard.py); Playwright drives it, with no
# browser download of its own (none works here)
CHROMIUM ?= /usr/bin/chromium
browser:
	@test -x $(CHROMIUM) || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    echo "make: installing Debian's chromium for the browser test"; \
	    DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends chromium >/dev/null \
	    || { apt-get update -q >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y -q \
	         --no-install-recommends chromium >/dev/null; }; \
	  else \
	    echo "make: the browser test needs chromium at $(CHROMIUM): sudo apt-get install chromium" >&2; \
	    exit 1; \
	  fi; }

# PYTEST_ARGS: a part of the suite, e.g. make test PYTEST_ARGS=test/test_nodes.py
PYTEST_ARGS ?=
test: setup browser
	AUV_FTC_CHROMIUM=$(CHROMIUM) $(PY) -m pytest $(PYTEST_ARGS)

docker-test: setup
	docker/test.sh

lint: setup
	$(VENV)/bin/ruff check src test docs examples
	$(VENV)/bin/ruff format --check src test docs examples
	$(VENV)/bin/mypy

bench: setup
	$(VENV)/bin/auv-ftc bench sim --scenario paper --breakdown

clean:
	rm -rf $(VENV) results .pytest_cache
