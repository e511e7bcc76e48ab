"""An intent model: its GHMMs, its feature arrangement, and its file (§4.1, §4.3).

- naive: one GHMM per intention, named pick_0..pick_2, place_0..place_2
  (5 states in the paper), observations `features.naive_features`;
- semantic: two GHMMs named pick and place (4 states), observations
  `features.semantic_features`; scores any number of objects.

A model file is one `hmm.ModelBank` (.npz, the library's format: the HMMs,
feature_names, window_s, and free metadata in metadata.json, readable with
`unzip -p semantic.npz metadata.json`). The metadata intent needs: format,
kind, grasp_state, kappa, n_states, the training summary (operators, trials,
per-HMM restart log-likelihoods) and the git commit. `load_model` refuses a
file whose format, metadata, HMM names, feature size or feature names do not
match its kind, naming the file and what is wrong (`hmm.ModelFileError`, a
ValueError; FileNotFoundError for a missing file).
"""
import os
import subprocess
from dataclasses import dataclass, field
from typing import Optional, Tuple, Union

from ..hmm import GaussianHMM, ModelBank
from .features import MODEL_KINDS, AoiLayout, FeatureBuilder, feature_names, model_of_intent

# 2: an hmm.ModelBank file (1 was the stand-in engine's .npz + .json)
FORMAT = "gaze_intent_model/2"
MODEL_NAMES = ("naive", "semantic", "naive_no_gs", "semantic_no_gs")


def model_spec(name: str) -> Tuple[str, bool]:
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
    # the default Δt it was trained for (the node's window_s overrides it)
    window_s: float = 0.9

    def __post_init__(self):
        self.builder = FeatureBuilder(self.kind, self.grasp_state)

    @property
    def name(self) -> str:
        return self.kind + ("" if self.grasp_state else "_no_gs")

    def hmm_for(self, intent: str) -> GaussianHMM:
        key = model_of_intent(self.kind, intent)
        if key not in self.hmms:
            raise ValueError("model %s has no HMM for intent %s (has %s)"
                             % (self.model_id, intent, ", ".join(sorted(self.hmms))))
        return self.hmms[key]

    def check_layout(self, layout: AoiLayout) -> None:
        """`ValueError` if this model cannot score the scene's AoIs."""
        self.builder.check_layout(layout)
        for intent in layout.intent_names():
            self.hmm_for(intent)


def git_commit(repo_dir: Optional[str] = None) -> str:
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"],
                              cwd=repo_dir or os.path.dirname(__file__),
                              capture_output=True, text=True, timeout=5).stdout.strip()
    except Exception:  # noqa: BLE001  (no git: metadata says so)
        return ""


def save_model(path: Union[str, os.PathLike], model: IntentModel) -> None:
    """Write `model` as one hmm.ModelBank file (the directory is created)."""
    meta = dict(model.metadata)
    meta.pop("window_s", None)           # a field of the bank, not free metadata
    meta.update(format=FORMAT, kind=model.kind, grasp_state=model.grasp_state)
    bank = ModelBank(dict(model.hmms), feature_names=feature_names(model.kind, model.grasp_state),
                     window_s=float(model.window_s), metadata=meta)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    bank.save(path)


def load_model(path: Union[str, os.PathLike],
               expect_kind: Optional[str] = None) -> IntentModel:
    """Load and validate a model file; ValueError (hmm.ModelFileError) / FileNotFoundError on
    anything wrong."""
    if not os.path.exists(path):
        raise FileNotFoundError("model file %s does not exist" % path)
    bank = ModelBank.load(path)
    meta = dict(bank.metadata)
    if meta.get("format") != FORMAT:
        raise ValueError("model file %s: format %r, expected %r"
                         % (path, meta.get("format"), FORMAT))
    kind = meta.get("kind")
    if kind not in MODEL_KINDS:
        raise ValueError("model file %s: kind %r unknown" % (path, kind))
    if expect_kind is not None and kind != expect_kind:
        raise ValueError("model file %s holds a %s model, the node was configured for %s"
                         % (path, kind, expect_kind))
    gs = meta.get("grasp_state", True)
    if not isinstance(gs, bool):
        raise ValueError("model file %s: grasp_state %r is not true/false" % (path, gs))
    names = feature_names(kind, gs)
    arrangement = "%s%s arrangement" % (kind, "" if gs else " (no grasp state)")
    expected = {"naive": {"pick_0", "pick_1", "pick_2", "place_0", "place_1", "place_2"},
                "semantic": {"pick", "place"}}[kind]
    if set(bank.models) != expected:
        raise ValueError("model file %s: HMMs %s, a %s model has %s"
                         % (path, sorted(bank.models), kind, sorted(expected)))
    if bank.n_features != len(names):
        raise ValueError("model file %s: its HMMs have %d features, the %s has %d (%s)"
                         % (path, bank.n_features, arrangement, len(names), ", ".join(names)))
    if bank.feature_names is None or list(bank.feature_names) != names:
        raise ValueError("model file %s: feature_names %s do not match the %s %s"
                         % (path, None if bank.feature_names is None else list(bank.feature_names),
                            arrangement, names))
    if bank.window_s is None:
        raise ValueError("model file %s: no window_s" % path)
    return IntentModel(kind, gs, dict(bank.models), meta, model_id=os.path.basename(path),
                       window_s=bank.window_s)
