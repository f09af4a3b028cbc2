# holefill: `make demo` runs the whole job on the embedded default scene, `make test` the tests.
# Both make .venv first when it is missing or out of date.

VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
PACKAGE_FILES := $(wildcard src/*/setup.py src/*/package.xml)

.PHONY: setup demo test bench lint clean

setup: $(STAMP)

$(STAMP): requirements.txt scripts/setup.sh $(PACKAGE_FILES)
	bash scripts/setup.sh

demo: setup
	AMENT_PREFIX_PATH=$(CURDIR)/$(VENV) $(BIN)/holefill demo --out demo_out

test: setup
	AMENT_PREFIX_PATH=$(CURDIR)/$(VENV) $(BIN)/python -m pytest -q --timeout=300 tests

bench: setup
	@for script in bench/*.py; do \
		echo "== $$script"; \
		AMENT_PREFIX_PATH=$(CURDIR)/$(VENV) $(BIN)/python $$script || exit 1; \
	done

lint: setup
	$(BIN)/ruff check src tests bench

clean:
	rm -rf $(VENV) demo_out ros2_ws/build ros2_ws/install ros2_ws/log
