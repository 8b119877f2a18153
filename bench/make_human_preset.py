"""Re-make the bundled `human` preset: eyeviewer fit on lookAtPoint_EL, over a base.

    python bench/make_human_preset.py [--data ../shared/data/lookAtPoint_EL]

The base (assets/presets/human-base.toml) holds the values the data cannot
determine (PSO frequency and damping, drift relaxation, tremor) and
the starting point; every parameter the fit determines comes from the five fully
labelled recordings (Zemblys et al. 2018, MIT).  The result is written to
assets/presets/human.toml with its provenance; bench/validate_human.py measures it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from eyeviewer.analysis.datasets import LOOKATPOINT_SUBJECTS
from eyeviewer.fit import fit
from eyeviewer.io.presets import dumps_preset, load_preset

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(ROOT.parent / "shared" / "data" / "lookAtPoint_EL"))
    a = ap.parse_args()
    paths = [Path(a.data) / f"lookAtPoint_EL_S{s}.npy" for s in LOOKATPOINT_SUBJECTS]
    base = load_preset(ROOT / "assets" / "presets" / "human-base.toml")
    res = fit(paths, base)
    head = ["# eyeviewer preset `human`: gaze like a person's recorded by an EyeLink 1000 at",
            "# 1000 Hz (chin rest), made by bench/make_human_preset.py: `eyeviewer fit` on the",
            "# hand-labelled lookAtPoint_EL recordings S1, S2, S4, S5, S6 (Zemblys, Niehorster,",
            "# Komogortsev & Holmqvist 2018, Behav Res Methods 50:160-181; MIT licence) over",
            "# human-base.toml, which holds what those data cannot determine:"]
    head += [f"#   {k} ({why})" for k, why in sorted(res.estimates.kept.items())]
    head += ["# bench/validate_human.py measures it against the data (README quotes it)."]
    text = dumps_preset(res.params, "Human-like, fitted to EyeLink 1000 data (lookAtPoint_EL): "
                        "skewed saccades, PSOs, drift, microsaccades, corrective saccades, "
                        "free viewing, persistent drift, tracker noise per run")
    text = text.replace("# eyeviewer preset\n", "\n".join(head) + "\n", 1)
    out = ROOT / "assets" / "presets" / "human.toml"
    out.write_text(text)
    print(f"wrote {out}: {len(res.estimates.values)} fitted, {len(res.estimates.kept)} from the "
          "base")


if __name__ == "__main__":
    main()
