# The two commands a newcomer needs: `make demo` (set up + main job) and `make test`.
VENV   ?= .venv
PYTHON ?= python3
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: setup test demo clean

setup: $(STAMP)

$(STAMP): requirements.txt setup.py scripts/build_interfaces.sh $(wildcard interfaces/*/* interfaces/*/*/*)
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --upgrade pip >/dev/null
	$(PY) -m pip install -r requirements.txt
	$(PY) -m pip install --no-deps -e .
	bash scripts/build_interfaces.sh $(VENV)
	touch $(STAMP)

test: setup
	$(PY) -m pytest -q test

demo: setup
	$(VENV)/bin/rgg demo

clean:
	rm -rf $(VENV) out
