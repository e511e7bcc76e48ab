"""The paper's reported numbers, one place (Fuchs & Belardinelli 2021).

Fractions in [0, 1]. Keys follow metrics.json: model name, then configuration
("lined_up", "triangle"). A number the paper does not report is absent (the
report prints "-").
"""

CHANCE = {"with_gs": 1.0 / 6.0, "without_gs": 1.0 / 3.0}   # §4.2 and §4.4

# Table 1 (accuracy) and Table 2 (predictability), with / without grasp state, Δt = 0.9 s
# lined-up and 1.3 s triangle (§4.2, the optimal windows of Fig. 12).
TABLE_1_ACCURACY = {
    "naive": {"lined_up": 0.783, "triangle": 0.753},
    "naive_no_gs": {"lined_up": 0.535, "triangle": 0.515},
    "semantic": {"lined_up": 0.880, "triangle": 0.897},
    "semantic_no_gs": {"lined_up": 0.546, "triangle": 0.588},
}
TABLE_2_PREDICTABILITY = {
    "naive": {"lined_up": 0.771, "triangle": 0.782},
    "naive_no_gs": {"lined_up": 0.985, "triangle": 0.990},
    "semantic": {"lined_up": 0.705, "triangle": 0.719},
    "semantic_no_gs": {"lined_up": 0.985, "triangle": 0.992},
}

# Table 3: the fixation baseline (§4.5). The paper reports Δt = 0.9 only for lined-up
# and Δt = 1.3 only for triangle (each configuration's GHMM window).
TABLE_3_FIXATION = {
    "fixation_0.5": {"lined_up": (0.660, 0.470), "triangle": (0.624, 0.538)},
    "fixation_0.9": {"lined_up": (0.610, 0.370)},
    "fixation_1.3": {"triangle": (0.563, 0.379)},
    "fixation_1.5": {"lined_up": (0.521, 0.241), "triangle": (0.543, 0.350)},
    "fixation_2.0": {"lined_up": (0.426, 0.161), "triangle": (0.488, 0.284)},
}
FIXATION_WINDOWS_S = (0.5, 0.9, 1.3, 1.5, 2.0)

# Fig. 12 / §4.2 text: the optimum of the window sweep of the naive model.
WINDOW_OPTIMUM = {
    "lined_up": {"window_s": 0.9, "accuracy": 0.78, "predictability": 0.77},
    "triangle": {"window_s": 1.3, "accuracy": 0.75, "predictability": 0.78},
}
WINDOW_SWEEP_S = tuple(round(0.3 + 0.1 * k, 1) for k in range(18))   # Fig. 12: 0.3 ... 2.0 s
DEFAULT_WINDOW_S = {"lined_up": 0.9, "triangle": 1.3}

# §4.1: model sizes and training protocol.
N_STATES = {"naive": 5, "semantic": 4}
KAPPA = 0.0
TRAIN_SEQUENCES = 160        # 19-31 per naive model, two users, lined-up, successful only
TEST_SEQUENCES = {"lined_up": 128, "triangle": 156}


def accuracy(model, configuration):
    """The paper's accuracy for a metrics.json model name, or None."""
    if model.startswith("fixation_"):
        v = TABLE_3_FIXATION.get(model, {}).get(configuration)
        return v[0] if v else None
    return TABLE_1_ACCURACY.get(model, {}).get(configuration)


def predictability(model, configuration):
    if model.startswith("fixation_"):
        v = TABLE_3_FIXATION.get(model, {}).get(configuration)
        return v[1] if v else None
    return TABLE_2_PREDICTABILITY.get(model, {}).get(configuration)
