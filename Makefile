# Gaze-based shared autonomy: see README.md for what each target does and how long it takes.
SHELL := /bin/bash
.DEFAULT_GOAL := help
ENV := source tools/env.sh &&

SPEC ?= config/datasets/paper.yaml
BAGS ?= bags/dataset
MODELS ?= models
REPORT ?= paper
JOBS ?= 2
IMAGE_BAGS ?= bags/imitation
SEEDS ?= 0,1,2

.PHONY: help setup test test-fast run dataset train eval bench closed-loop gaze-following train-imitation eval-imitation clean
help:
	@echo "make setup      build .venv and the colcon workspace (idempotent)"
	@echo "make run        the main job: the live ROS 2 graph for a short session [ESTIMATOR=semantic|naive|lstm]"
	@echo "make test       setup if needed, then the whole pytest suite (incl. slow)"
	@echo "make lint       ament_flake8 over src/ (tools/flake8.ini); make test runs it first"
	@echo "make test-fast  the suite without tests marked slow"
	@echo "make dataset    generate bags: SPEC=$(SPEC) BAGS=$(BAGS) [EXECUTOR=local|ray; ray if RAY_ADDRESS is set]"
	@echo "make train      train the GHMMs and the LSTM heat maps: BAGS=$(BAGS) MODELS=$(MODELS)"
	@echo "make eval       evaluate: BAGS=$(BAGS) MODELS=$(MODELS) REPORT=$(REPORT)"
	@echo "make closed-loop  assistance on/off on unseen operators, paired (~10 min): MODELS=$(MODELS) REPORT=$(REPORT) [TRIALS=2 MODES=\"off blend autopilot\" SEED=2051 PAIRED=1; TRIALS=3: the headline's batch 2051 whole]"
	@echo "make bench      every benchmark in bench/"
	@echo "make gaze-following  seed 004's actor-critic gaze-following experiment: reports/gaze_following/"
	@echo "make train-imitation  seed 000: gaze MDN + both policies on image bags (datagen --view-rate): IMAGE_BAGS=$(IMAGE_BAGS)"
	@echo "make eval-imitation   seed 000: the policies in closed loop, 3 conditions: [TRIALS=9 SEEDS=0,1,2]"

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
	@$(ENV) ESTIMATOR=$(ESTIMATOR) python -m gaze_intent_experiments.run_main

dataset: setup
	@$(ENV) python -m gaze_intent_experiments.datagen.generate --spec $(SPEC) --out $(BAGS) --jobs $(JOBS) \
	  $(if $(EXECUTOR),--executor $(EXECUTOR))

train: setup
	@$(ENV) python -m gaze_intent_experiments.intent.train --bags $(BAGS) --models $(MODELS) --jobs $(JOBS)
	@$(ENV) nice python -m gaze_intent_experiments.intent.train_heatmap --bags $(BAGS) --models $(MODELS) --jobs $(JOBS)

eval: setup
	@$(ENV) python -m gaze_intent_experiments.intent.evaluate --bags $(BAGS) --models $(MODELS) --report $(REPORT) --jobs $(JOBS)

closed-loop: setup
	@$(ENV) nice python -m gaze_intent_experiments.closed_loop --models $(MODELS) --report $(REPORT)_closed_loop \
	  --trials $(or $(TRIALS),2) --modes $(or $(MODES),off blend autopilot) --seed $(or $(SEED),2051) --jobs $(JOBS) \
	  $(if $(filter 1,$(or $(PAIRED),1)),--paired)

bench: setup
	@$(ENV) python bench/run_all.py

gaze-following: setup
	@$(ENV) python -m gaze_intent_experiments.gaze_following.experiment --report reports/gaze_following

train-imitation: setup
	@$(ENV) nice python -m gaze_intent_experiments.imitation.train_mdn --bags $(IMAGE_BAGS) --models $(MODELS)/imitation \
	  --report reports/imitation --epochs $(or $(MDN_EPOCHS),6) && \
	$(ENV) nice python -m gaze_intent_experiments.imitation.train_policy --bags $(IMAGE_BAGS) --models $(MODELS)/imitation \
	  --mdn $(MODELS)/imitation/gaze_mdn.npz --seeds $(SEEDS) --epochs $(or $(EPOCHS),12) --action $(or $(ACTION),keypose)

eval-imitation: setup
	@$(ENV) nice python -m gaze_intent_experiments.imitation.closed_loop --models $(MODELS)/imitation --report reports/imitation \
	  --trials $(or $(TRIALS),9) --seeds $(SEEDS) --jobs $(JOBS)

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log .stamps
