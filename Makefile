# Gaze-based shared autonomy: see README.md for what each target does and how long it takes.
SHELL := /bin/bash
.DEFAULT_GOAL := help
ENV := source tools/env.sh &&

.PHONY: help setup test test-fast run clean
help:
	@echo "make setup      build .venv and the colcon workspace (idempotent)"
	@echo "make run        the main job: the live ROS 2 graph for a short session"
	@echo "make test       setup if needed, then the whole pytest suite (incl. slow)"
	@echo "make test-fast  the suite without tests marked slow"

setup:
	@tools/setup.sh

test: setup
	@$(ENV) python -m pytest -q

test-fast: setup
	@$(ENV) python -m pytest -q -m "not slow"

run: setup
	@$(ENV) python -m gaze_intent_nodes.tools.run_main

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log .stamps
