"""``docs/figure-numbers.md``: the numbers the committed figures report, rendered from their
summaries (``figures/<id>.json``) by this one script, so that the docs cannot drift from the
data: ``tests/test_figure_numbers.py`` fails when the committed page differs from a fresh
rendering.  After re-making a figure:

    python -m cavities.figures.numbers --write     # rewrites docs/figure-numbers.md
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys

from ..analysis.collapse_summary import power_law_fit

#: the repository's figures and the page rendered from them
REPO = os.path.join(os.path.dirname(__file__), "..", "..")
PAGE = os.path.join("docs", "figure-numbers.md")


def _f(v, fmt=".4g"):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return format(v, fmt)


def _table(head, rows):
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def _fig2(s):
    out = []
    if "fig2_4" in s:
        q = s["fig2_4"]
        out.append(f"**Fig 2.4** binodal {_f(q['binodal'][0])} / {_f(q['binodal'][1])}; final phi_g "
                   f"{_f(q['final_min'])} ... {_f(q['final_max'])}.")
    if "fig2_5" in s:
        q = s["fig2_5"]
        out.append("**Fig 2.5** RMS against Appendix B: " + ", ".join(
            f"{_f(r, '.3g')} (Gamma_2 = {g:g})" for g, r in zip(q["Gamma2"], q["rms"]))
            + f"; sharp-interface delta = {_f(q['delta_sharp'])}.")
    if "fig2_6" in s:
        q = s["fig2_6"]
        out.append("**Fig 2.6** front: " + ", ".join(f"{_f(x, '.3f')} (t = {t:g})" for t, x in zip(q["times"], q["front"])) + ".")
    return out


def _fig3(s):
    out = []
    if "fig3_1" in s:
        q = s["fig3_1"]
        rows = [(f"{p['t']:g}", p["state"], p["count"], _f(p["max_phi_g"], ".3f"), _f(p["packing_phi_s"], ".4f"))
                for p in q["snapshots"]]
        out += ["**Fig 3.1** (N = %d, %d steps):" % (q["cells"], q["stats"]["steps"]), "",
                _table(("t", "state", "regions", "max phi_g", "packing phi_s"), rows)]
    if "fig3_2" in s:
        pts = s["fig3_2"]["points"]
        n_cav = sum(p["state"] == "cavities" for p in pts)
        out.append(f"**Fig 3.2**: {len(pts)} runs, cavities in {n_cav}, pore-bubbles in "
                   f"{sum(p['state'] == 'pore-bubbles' for p in pts)}, other {len(pts) - n_cav - sum(p['state'] == 'pore-bubbles' for p in pts)}.")
    if "fig3_4" in s:
        q = s["fig3_4"]
        rows = [(f"{r['D']:g}", f"{r['formed']}/{r['runs']}", f"{_f(r['mean'], '.4f')} +- {_f(r['std'], '.4f')}",
                 f"{_f(r['half_spacing_mean'], '.4f')} +- {_f(r['half_spacing_std'], '.4f')}", _f(r["lsa_delta_g"], ".4f"))
                for r in q["rows"]]
        out += ["", f"**Fig 3.4** (D_c = {_f(q['D_c'])}):", "",
                _table(("D", "formed", "width at formation", "half spacing", "pi/k*"), rows)]
    if "fig3_7" in s:
        q = s["fig3_7"]
        out.append("**Fig 3.7** cavity = pore-bubble crossover: " + ", ".join(
            f"D = {_f(v[0], '.3f')} (chi_gs = {k})" for k, v in q["crossover_D"].items() if v) + ".")
    return out


def _fig4(s):
    out = []
    if "fig4_2" in s:
        q = s["fig4_2"]
        out.append(f"**Fig 4.2** delta_1 = {_f(q['delta_1'], '.5f')}, delta_2 = {_f(q['delta_2'])}, sigma_plat = "
                   f"{_f(q['sigma_plat'], '.5f')} (coexistence {_f(q['sigma_plat_coexistence'], '.5f')}; trend "
                   f"{_f(q['sigma_plat_trend'], '.2g')}, ripple {_f(q['sigma_plat_ripple'], '.2g')}), S_g plateau / core "
                   f"{_f(q['S_g_plat'])} / {_f(q['S_g_core'])}, {q['steps']} steps.")
    if "fig4_3" in s:
        rows = [(f"{q['D']:g}", f"{q['chi_gs']:g}", _f(q["delta_1"], ".4f"), _f(q["delta_2"], ".4f"),
                 _f(q["sigma_plat"], ".4f"), _f(q["sigma_plat_coexistence"], ".4f"), _f(q["delta_breakthrough"]))
                for q in s["fig4_3"]["cases"]]
        c = [q for q in s["fig4_3"]["cases"] if q["D"] == 0.5]
        a, b = power_law_fit([q["chi_gs"] for q in c], [q["sigma_plat"] for q in c])
        out += ["", f"**Fig 4.3** (fit over D = 0.5: sigma_plat = {a:.3f} chi_gs^{b:.2f}):", "",
                _table(("D", "chi_gs", "delta_1", "delta_2", "sigma_plat", "coexistence", "gas at piston"), rows)]
    if "fig4_4" in s:
        q = s["fig4_4"]
        out.append(f"**Fig 4.4** collapse at delta = {_f(q['delta_collapse'])} (sigma {_f(q['sigma_collapse'])}), "
                   f"re-formation at {_f(q['delta_reform'])} (sigma {_f(q['sigma_reform'])}), Delta_g after it "
                   f"{_f(q['Delta_g_after_reform'])} (start {_f(q['Delta_g_start'])}).")
    if "fig4_6" in s:
        q = s["fig4_6"]
        out.append(f"**Fig 4.6** pore-bubble onset delta = {_f(q['pore_bubble_onset'], '.4f')}, global from "
                   f"{_f(q['exchange_delta'][0], '.4f')}.")
    if "fig4_7" in s:
        q = s["fig4_7"]
        fa, fb, fc = q["fit_sigma_plat"], q["fit_liquid_saturation"], q["fit_liquid_saturation_core"]
        plat = [c for c in q["a"] + q["b"] if c["sigma_plat"] is not None]
        dev = [100 * (c["sigma_plat"] / c["sigma_plat_coexistence"] - 1) for c in plat]
        out.append(f"**Fig 4.7** ({len(q['a']) + len(q['b'])} cases, {len(plat)} with a plateau): sigma_plat = "
                   f"{fa['coefficient']:.4f} chi_gs^{fa['exponent']:.3f} (thesis 0.3 chi_gs^1.44); 1 - S_g bar = "
                   f"{fb['coefficient']:.3f} chi_gl^{fb['exponent']:.3f} (thesis 0.86 chi_gl^-1.52); core "
                   f"{fc['coefficient']:.3f} chi_gl^{fc['exponent']:.3f}; plateaus {min(dev):+.2f} % ... "
                   f"{max(dev):+.2f} % of the coexistence.")
    return out


def render(figures_dir=os.path.join(REPO, "figures")):
    """The page, from the summaries in ``figures_dir``."""
    s = {}
    for name in sorted(os.listdir(figures_dir)):
        if name.endswith(".json"):
            with open(os.path.join(figures_dir, name)) as fh:
                s[name[:-5]] = json.load(fh)
    parts = ["# The committed figures' numbers", "",
             "Rendered from `figures/<id>.json` by `python -m cavities.figures.numbers --write`; do not edit",
             "by hand (`tests/test_figure_numbers.py` compares this page with a fresh rendering).", ""]
    for title, lines in (("Chapter 2", _fig2(s)), ("Chapter 3", _fig3(s)), ("Chapter 4", _fig4(s))):
        if lines:
            parts += [f"## {title}", ""] + [line for item in lines for line in (item, "")]
    text = "\n".join(parts)
    while "\n\n\n" in text:
        text = text.replace("\n\n\n", "\n\n")
    return text.rstrip("\n") + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help=f"write {PAGE} (else print it)")
    args = ap.parse_args(argv)
    text = render()
    if args.write:
        with open(os.path.join(REPO, PAGE), "w") as fh:
            fh.write(text)
    else:
        sys.stdout.write(text)


if __name__ == "__main__":
    main()
