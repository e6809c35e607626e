# Regenerates the checked-in gRPC stubs from proto/ (needs pyproject's `test` extra).
PYTHON ?= python3

.PHONY: stubs test
stubs:
	$(PYTHON) tools/generate_stubs.py

test:
	$(PYTHON) -m pytest tests
