"""intent.evaluate's run() on the paper dataset with a 3-window sweep, at either side of issue 16.

    python reports/refactor_check/eval_small.py MODULE REPORT_DIR

MODULE is the evaluate module of the checkout on sys.path: gaze_intent_nodes.intent.evaluate
before the refactor (74350d9), gaze_intent_experiments.intent.evaluate after it. The training
config is the checkout's config/training.yaml (run from its top folder).
"""
import importlib
import sys

BAGS = "/work/data/paper"
MODELS = "/work/wt-ref/models"
SWEEP_S = (0.6, 0.9, 1.3)

if __name__ == "__main__":
    mod = importlib.import_module(sys.argv[1])
    train = importlib.import_module(sys.argv[1].rsplit(".", 1)[0] + ".train")
    mod.run(BAGS, MODELS, sys.argv[2], train.load_config(None), sweep=SWEEP_S, jobs=1)
