"""An intent model: its GHMMs, its feature arrangement, and its file (§4.1, §4.3).

- naive: one GHMM per intention, named pick_0..pick_2, place_0..place_2
  (5 states in the paper), observations `features.naive_features`;
- semantic: two GHMMs named pick and place (4 states), observations
  `features.semantic_features`; scores any number of objects.

A model file is the HMM bank (.npz) plus JSON metadata (`engine.save_bank`):
kind, grasp_state, feature_names, window_s, kappa, n_states, training summary,
git commit. `load_model` refuses a file whose metadata, HMM names or feature
size do not match its kind, naming the file and what is wrong.
"""
import os
import subprocess
from dataclasses import dataclass, field

from . import engine
from .features import MODEL_KINDS, FeatureBuilder, feature_names, model_of_intent

FORMAT = "gaze_intent_model/1"
MODEL_NAMES = ("naive", "semantic", "naive_no_gs", "semantic_no_gs")


def model_spec(name):
    """metrics/model name -> (kind, grasp_state)."""
    if name not in MODEL_NAMES:
        raise ValueError("model name %r unknown (one of %s)" % (name, ", ".join(MODEL_NAMES)))
    return name.split("_", 1)[0], not name.endswith("_no_gs")


@dataclass
class IntentModel:
    kind: str
    grasp_state: bool
    hmms: dict
    metadata: dict = field(default_factory=dict)
    model_id: str = ""

    def __post_init__(self):
        self.builder = FeatureBuilder(self.kind, self.grasp_state)

    @property
    def name(self):
        return self.kind + ("" if self.grasp_state else "_no_gs")

    @property
    def window_s(self):
        return float(self.metadata.get("window_s", 0.9))

    def hmm_for(self, intent):
        key = model_of_intent(self.kind, intent)
        if key not in self.hmms:
            raise ValueError("model %s has no HMM for intent %s (has %s)" % (self.model_id, intent,
                                                                            ", ".join(sorted(self.hmms))))
        return self.hmms[key]

    def check_layout(self, layout):
        """ValueError if this model cannot score the scene's AoIs."""
        self.builder.check_layout(layout)
        for intent in layout.intent_names():
            self.hmm_for(intent)


def git_commit(repo_dir=None):
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], cwd=repo_dir or os.path.dirname(__file__),
                              capture_output=True, text=True, timeout=5).stdout.strip()
    except Exception:  # noqa: BLE001  (no git: metadata says so)
        return ""


def save_model(path, model):
    meta = dict(model.metadata)
    meta.update(format=FORMAT, kind=model.kind, grasp_state=model.grasp_state,
                feature_names=feature_names(model.kind, model.grasp_state))
    engine.save_bank(path, model.hmms, meta)


def load_model(path, expect_kind=None):
    """Load and validate a model file; ValueError/FileNotFoundError on anything wrong."""
    hmms, meta = engine.load_bank(path)
    if meta.get("format") != FORMAT:
        raise ValueError("model file %s: format %r, expected %r" % (path, meta.get("format"), FORMAT))
    kind = meta.get("kind")
    if kind not in MODEL_KINDS:
        raise ValueError("model file %s: kind %r unknown" % (path, kind))
    if expect_kind is not None and kind != expect_kind:
        raise ValueError("model file %s holds a %s model, the node was configured for %s"
                         % (path, kind, expect_kind))
    gs = bool(meta.get("grasp_state", True))
    names = feature_names(kind, gs)
    if list(meta.get("feature_names", [])) != names:
        raise ValueError("model file %s: feature_names %s do not match the %s%s arrangement %s"
                         % (path, meta.get("feature_names"), kind, "" if gs else " (no grasp state)", names))
    expected = {"naive": {"pick_0", "pick_1", "pick_2", "place_0", "place_1", "place_2"},
                "semantic": {"pick", "place"}}[kind]
    if set(hmms) != expected:
        raise ValueError("model file %s: HMMs %s, a %s model has %s" % (path, sorted(hmms), kind, sorted(expected)))
    for n, h in hmms.items():
        if h.n_features != len(names):
            raise ValueError("model file %s: HMM %s has %d features, the %s arrangement has %d (%s)"
                             % (path, n, h.n_features, kind, len(names), ", ".join(names)))
    return IntentModel(kind, gs, hmms, meta, model_id=os.path.basename(path))
