# Gaze-based shared autonomy: see README.md for what each target does and how long it takes.
SHELL := /bin/bash
.DEFAULT_GOAL := help
ENV := source tools/env.sh &&

SPEC ?= config/datasets/paper.yaml
BAGS ?= bags/dataset
MODELS ?= models
REPORT ?= paper
JOBS ?= 2

.PHONY: help setup test test-fast run dataset train eval bench closed-loop gaze-following clean
help:
	@echo "make setup      build .venv and the colcon workspace (idempotent)"
	@echo "make run        the main job: the live ROS 2 graph for a short session"
	@echo "make test       setup if needed, then the whole pytest suite (incl. slow)"
	@echo "make lint       ament_flake8 over src/ (tools/flake8.ini); make test runs it first"
	@echo "make test-fast  the suite without tests marked slow"
	@echo "make dataset    generate bags: SPEC=$(SPEC) BAGS=$(BAGS)"
	@echo "make train      train the GHMMs: BAGS=$(BAGS) MODELS=$(MODELS)"
	@echo "make eval       evaluate: BAGS=$(BAGS) MODELS=$(MODELS) REPORT=$(REPORT)"
	@echo "make closed-loop  assistance on/off on unseen operators: MODELS=$(MODELS) REPORT=$(REPORT) [TRIALS=12 MODES=\"off blend expected\" SEED=4242 PAIRED=1]"
	@echo "make bench      every benchmark in bench/"
	@echo "make gaze-following  seed 004's actor-critic gaze-following experiment: reports/gaze_following/"

setup:
	@tools/setup.sh

.PHONY: lint
lint: setup
	@$(ENV) set -o pipefail; ament_flake8 --config tools/flake8.ini src | grep -v '^\* \|^Checked files:\|^$$'

test: setup lint
	@$(ENV) python -m pytest -q

test-fast: setup
	@$(ENV) python -m pytest -q -m "not slow"

run: setup
	@$(ENV) python -m gaze_intent_experiments.run_main

dataset: setup
	@$(ENV) python -m gaze_intent_experiments.datagen.generate --spec $(SPEC) --out $(BAGS) --jobs $(JOBS)

train: setup
	@$(ENV) python -m gaze_intent_experiments.intent.train --bags $(BAGS) --models $(MODELS) --jobs $(JOBS)

eval: setup
	@$(ENV) python -m gaze_intent_experiments.intent.evaluate --bags $(BAGS) --models $(MODELS) --report $(REPORT) --jobs $(JOBS)

closed-loop: setup
	@$(ENV) nice python -m gaze_intent_experiments.closed_loop --models $(MODELS) --report $(REPORT)_closed_loop \
	  --trials $(or $(TRIALS),12) --modes $(or $(MODES),off blend expected) --seed $(or $(SEED),4242) --jobs $(JOBS) \
	  $(if $(PAIRED),--paired)

bench: setup
	@$(ENV) python bench/run_all.py

gaze-following: setup
	@$(ENV) python -m gaze_intent_experiments.gaze_following.experiment --report reports/gaze_following

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log .stamps
