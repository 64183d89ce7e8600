"""Beyond the thesis (§6.1.1, §5.2), in 2D: the gas-liquid separation of Fig 2.4 on a periodic
square (spinodal decomposition, then coarsening), and gas injected at the centre of a rigid
medium saturated with the wetting liquid with the pressure solved (scene ``injection``), in a
homogeneous medium and in media whose chi' is a random field of given spread and correlation
length."""
from __future__ import annotations

import numpy as np

from .. import physics
from ..parameters import Parameters
from ..analysis.coarsening import spinodal_summary
from ..analysis.fronts import RaySampler
from ..sweep import Case
from .fields2d import draw_cells
from .pipeline import Figure, register
from .style import save, shades

#: the 2D Fig 2.4: the thesis's parameters (preset fig2_4: Mr = 50, chi_gl = 3.5, Gamma = 2e-4,
#: phi_g 0.55 +- 0.01) on 256^2 cells (sqrt(Gamma) = 3.6 cells) to t = 1e-3; the quick one on
#: 48^2 with Gamma = 2e-3 (2.1 cells), whose slower spinodal stage takes ten times as long
_SPINODAL_TIMES = (0.0, 1e-5, 2e-5, 4e-5, 1e-4, 2e-4, 4e-4, 1e-3)
FIG2D_SPINODAL = dict(cells=(256, 256), set_values={}, times=_SPINODAL_TIMES)
FIG2D_SPINODAL_QUICK = dict(cells=(48, 48), set_values={"Gamma": 2e-3}, times=tuple(10 * t for t in _SPINODAL_TIMES))


def _cases_spinodal(quick):
    q = FIG2D_SPINODAL_QUICK if quick else FIG2D_SPINODAL
    return [Case("gas-liquid-2d", "gas-liquid", dict(q["set_values"]), cells=q["cells"], t_end=q["times"][-1],
                 times=q["times"], precision="single")]


def _plot_spinodal(results, png):
    import matplotlib.pyplot as plt
    r = results["gas-liquid-2d"]
    p = Parameters(**r.meta["parameters"])
    summary = spinodal_summary(r)
    lo, hi = summary["binodal"]
    t, phi = r.t, r["phi_g"]
    size = np.array([np.inf if x is None else x for x in summary["domain_size"]])
    onset = summary["times"].index(summary["coarsening_from"])
    exponent = summary["growth_exponent"]
    e_t, e = r.series["energy_t"], r.series["energy"]
    shown = list(range(2, len(t)))
    fig = plt.figure(figsize=(2.1 * len(shown) + 0.6, 5.4))
    grid = fig.add_gridspec(2, len(shown) + 1, height_ratios=(1.0, 1.1), width_ratios=[1.0] * len(shown) + [0.06])
    for j, k in enumerate(shown):
        ax = fig.add_subplot(grid[0, j])
        art = draw_cells(ax, r.geometry, phi[k], cmap="RdBu_r", vmin=0, vmax=1)
        ax.set_title(f"t = {t[k]:g}" + (" (longest interface)" if k == onset else ""), fontsize=8)
        ax.set(xticks=[], yticks=[], aspect="equal")
    fig.colorbar(art, cax=fig.add_subplot(grid[0, len(shown)]), label=r"$\phi_g$")
    third = max(len(shown) // 3, 1)
    axl = fig.add_subplot(grid[1, :third])
    axe = fig.add_subplot(grid[1, third:2 * third])
    axh = fig.add_subplot(grid[1, 2 * third:len(shown)])
    m = np.isfinite(size) & (t > 0)
    axl.loglog(t[m], size[m], "ko-", ms=3, label="2A/P (P: length of $\\phi_g$ = 1/2)")
    for power, ls in ((1 / 3, "--"), (1 / 4, ":")):
        axl.loglog(t[onset:], size[-1] * (t[onset:] / t[-1]) ** power, "r" + ls, lw=1, label=f"$t^{{{power:.2g}}}$")
    axl.set(xlabel="t", ylabel="domain size", title=f"growth exponent {exponent:.2f}" if exponent else "")
    axl.legend(fontsize=7)
    later = e_t > 0
    axe.loglog(e_t[later], e[later] - summary["energy_bulk"], "k-", lw=1)
    axe.set(xlabel="t", ylabel=r"$F - F_{\rm bulk}$ (interfaces)", title="free energy, every step")
    axh.hist(phi[-1], bins=80, range=(0, 1), color="0.4")
    for b in (lo, hi):
        axh.axvline(b, color="r", ls=":", lw=1)
    axh.set(xlabel=rf"$\phi_g$ at t = {t[-1]:g} (red: binodal)", ylabel="cells", yscale="log")
    fig.suptitle(rf"Fig 2.4 in 2D: gas-liquid separation (2.46)-(2.47), periodic, $M_r$ = {p.Mr:g}, "
                 rf"$\chi_{{gl}}$ = {p.chi_gl:g}, $\Gamma$ = {p.Gamma:g}, {r.meta['cells'][0]}$^2$ cells "
                 f"(not a thesis figure: the thesis ran it in 1D)", fontsize=8)
    fig.subplots_adjust(wspace=0.6, hspace=0.3, top=0.9, left=0.08, right=0.95, bottom=0.1)
    save(fig, png, tight=False)
    return dict(summary, cells=r.meta["cells"], solver=r.meta["solver"], solver_stats=r.meta.get("solver_stats"),
                wall_time=r.meta["wall_time"], steps=r.meta["stats"]["steps"], sweeps=r.meta["stats"]["sweeps"])


#: the injection figure: 64^2 cells, Gamma' = 1e-3 (the interface sqrt(Gamma') is 2 cells),
#: to t = 0.2 (mean front radius about 0.36 of the unit square) unless gas breaks through first
FIG2D_INJECTION = dict(cells=(64, 64), Gamma_prime=1e-3, t_end=0.2, snapshots=21,
                       correlations=(0.03, 0.06, 0.12), spreads=(0.3, 0.6), seed=1)
FIG2D_INJECTION_QUICK = dict(cells=(32, 32), Gamma_prime=4e-3, t_end=0.06, snapshots=4,
                             correlations=(0.12,), spreads=(0.6,), seed=1)


def _cases_injection(quick):
    q = FIG2D_INJECTION_QUICK if quick else FIG2D_INJECTION
    times = tuple(float(f"{t:.6g}") for t in np.linspace(0.0, q["t_end"], q["snapshots"]))
    base = {"Gamma_prime": q["Gamma_prime"], "seed": q["seed"]}
    cases = [Case("homogeneous", "injection", dict(base), cells=q["cells"], t_end=q["t_end"], times=times,
                  precision="single")]
    for s in q["spreads"]:
        for ell in q["correlations"]:
            cases.append(Case(f"spread={s:g},correlation={ell:g}", "injection",
                              dict(base, chi_spread=s, chi_correlation=ell), cells=q["cells"],
                              t_end=q["t_end"], times=times, precision="single"))
    return cases


def _front_history(r):
    sampler = RaySampler(r.x, r.meta["domain"]["length"], r.meta["domain"]["width"])
    return [sampler.front(S) if np.max(S) > 0.5 else None for S in r["S_g"]]


def _plot_injection(results, png):
    import matplotlib.pyplot as plt
    homogeneous = results["homogeneous"]
    spreads = sorted({r.meta["options"]["chi_spread"] for r in results.values()} - {0.0})
    ells = sorted({r.meta["options"]["chi_correlation"] for n, r in results.items() if n != "homogeneous"})
    common = min(len(r.t) for r in results.values())  # snapshots every run reached (none broke through before)
    t_show = float(homogeneous.t[common - 1])
    fronts = {n: _front_history(r) for n, r in results.items()}
    # (t, mean radius, tip radius) of every snapshot with a front
    histories = {n: np.array([(t, q["mean"], q["max"]) for t, q in zip(r.t, fronts[n]) if q is not None]).reshape(-1, 3)
                 for n, r in results.items()}
    shown = ["homogeneous"] + [f"spread={spreads[-1]:g},correlation={e:g}" for e in ells]
    fig = plt.figure(figsize=(max(3.0 * len(shown), 8.0) + 0.6, 6.8))
    grid = fig.add_gridspec(2, len(shown) + 1, height_ratios=(1.15, 1.0), width_ratios=[1.0] * len(shown) + [0.06])
    summary = {"t_compared": t_show, "cases": {}}
    for j, n in enumerate(shown):
        r = results[n]
        ax = fig.add_subplot(grid[0, j])
        art = draw_cells(ax, r.geometry, r["S_g"][common - 1], cmap="Blues", vmin=0, vmax=1)
        f = fronts[n][common - 1]
        if f is not None:
            c = np.array([r.meta["domain"]["length"], r.meta["domain"]["width"]]) / 2
            ax.plot(c[0] + f["radii"] * np.cos(f["angles"]), c[1] + f["radii"] * np.sin(f["angles"]), "r-", lw=0.8)
        o = r.meta["options"]
        ax.set_title("homogeneous" if n == "homogeneous" else
                     rf"$\chi'$ spread {o['chi_spread']:g}, $\ell$ = {o['chi_correlation']:g}", fontsize=8)
        ax.set(xticks=[], yticks=[])
    fig.colorbar(art, cax=fig.add_subplot(grid[0, len(shown)]), label=r"$S_g$ at t = %.3g (red: $S_g$ = 1/2)" % t_show)
    axw = fig.add_subplot(grid[1, : len(shown) // 2])
    axr = fig.add_subplot(grid[1, len(shown) // 2:len(shown)])
    for n, r in results.items():
        f = fronts[n][common - 1]
        b = r.meta["stop_info"] or {}
        hist = histories[n]
        # burst-like advance: the tip's advance between snapshots over the mean radius's (1 for a
        # front that grows evenly; a burst shows as a tip outrunning the mean), from the second interval
        tip, mean = (np.diff(hist[:, 2])[1:], np.diff(hist[:, 1])[1:]) if len(hist) > 2 else (np.array([]),) * 2
        summary["cases"][n] = dict(
            chi_spread=r.meta["options"]["chi_spread"], chi_correlation=r.meta["options"]["chi_correlation"],
            roughness=f["roughness"] if f else None, mean_radius=f["mean"] if f else None,
            max_radius=f["max"] if f else None, breakthrough_time=b.get("breakthrough_time"),
            volume_balance_error=b.get("error"), status=r.meta["status"],
            tip_burst=float(np.max(tip / mean)) if tip.size and np.all(mean > 0) else None,
            wall_time=r.meta["wall_time"], steps=r.meta["stats"]["steps"])
    h = summary["cases"]["homogeneous"]
    for s, colour in zip(spreads, shades(len(spreads), "Reds", lo=0.5)):
        row = [summary["cases"][f"spread={s:g},correlation={e:g}"]["roughness"] for e in ells]
        axw.plot(ells, row, "o-", color=colour, label=rf"spread {s:g}")
    axw.axhline(h["roughness"], color="k", ls="--", lw=1, label="homogeneous")
    axw.set(xscale="log", xlabel=r"correlation length $\ell$ of $\chi'$", ylabel="front roughness std(r)/mean(r)",
            title=f"at t = {t_show:.3g}")
    axw.legend(fontsize=7)
    phi = homogeneous.meta["parameters"]["phi0"]
    lo, hi = physics.symmetric_binodal(homogeneous.meta["options"]["chi_prime"])
    t = homogeneous.t
    rate = homogeneous.meta["options"]["rate"]
    axr.plot(t, np.sqrt(rate * t / (np.pi * phi * (hi - lo))), "k:", lw=1.5, label="mass balance, homogeneous")
    for n, colour in zip(shown, ["k"] + list(shades(len(shown) - 1, "viridis", lo=0.2))):
        if len(histories[n]):
            tt, mean, mx = histories[n].T
            axr.plot(tt, mean, "-", color=colour, lw=1, label=n.replace("spread=", "s=").replace("correlation=", "l="))
            axr.plot(tt, mx, "--", color=colour, lw=0.8)
    axr.set(xlabel="t", ylabel="front radius: mean (solid), tip (dashed)")
    axr.legend(fontsize=6)
    fig.suptitle(f"Gas injected at the centre of a rigid medium saturated with liquid (rate {rate:g}, phi {phi:g}, Mr "
                 f"{homogeneous.meta['parameters']['Mr']:g}, mean chi' {homogeneous.meta['options']['chi_prime']:g}, "
                 f"Gamma' {homogeneous.meta['options']['Gamma_prime']:g}, {homogeneous.meta['cells'][0]}^2 cells)\n"
                 "not a thesis figure: its §6.1.1 future work, with the pressure solved (docs/model-2d.md)", fontsize=8)
    fig.subplots_adjust(wspace=0.45, hspace=0.3, top=0.9)
    save(fig, png, tight=False)
    return summary


register(
    Figure("fig2d_spinodal", 6, "Fig 2.4 in 2D: gas-liquid spinodal decomposition and coarsening on a periodic "
           "square (2.46)-(2.47) at the thesis's parameters; the domain size 2A/P against time, the interface "
           "energy, and the bulk phases at the binodal",
           _cases_spinodal, _plot_spinodal),
)

register(
    Figure("fig2d_injection", 6, "Gas injection into a rigid medium in 2D with the pressure solved: the front "
           "in a homogeneous medium (a disk of the mass-balance radius) and in media with a random chi' field; "
           "the front's roughness against the field's correlation length and spread (§6.1.1, §5.2)",
           _cases_injection, _plot_injection),
)


#: the soft-injection figure: liquid injected at q = 0.2 through the inner wall (r = 0.2) of a
#: soft annulus (Fig 2.5's packing: phi0 0.5, D 2, varsigma 0.1), to steady state, with the
#: damage off (Theta = 1, against analysis.radial's undamaged solution with a held inner wall)
#: and on (the thesis's Theta = 1e-4, kappa_c = 1e-8: against its fully damaged solution with a
#: free edge); and the undamaged steady state over rates 0.02-0.5 at D = 2 (varsigma 0.1) and
#: D = 0.5 (varsigma 0).  Gamma2 = 1e-6: the sharp comparison's mixing potential and gradient
#: energy off (the damaged run keeps the preset's 1e-4, which sets its cavity edge's width)
#: ``large_rates`` at the first stiffness: large deformations towards the largest rate with a
#: steady state (4.21 at D = 2 with the held inner wall: at 3.5 J runs from 0.62 to 2.67)
FIG2D_SOFT_INJECTION = dict(cells=(32, 128), damaged_cells=(32, 128), rate_cells=(16, 64), rate=0.2,
                            rates=(0.02, 0.05, 0.1, 0.2, 0.5), stiffness=((2.0, 0.1), (0.5, 0.0)),
                            large_rates=(1.0, 2.0, 3.5))
FIG2D_SOFT_INJECTION_QUICK = dict(cells=(8, 32), damaged_cells=(8, 32), rate_cells=(8, 32), rate=0.2,
                                  rates=(0.02, 0.5), stiffness=((2.0, 0.1), (0.5, 0.0)), large_rates=(3.5,))
#: the damaged run is compared with its sharp solution beyond this radius, away from the
#: cavity's diffuse edge (the cavity reaches 0.2276 at q = 0.2; sqrt(Gamma2) = 0.01)
DAMAGED_BEYOND = 0.3
_SOFT_TIMES = (0.0, 20.0)  # the steady state is saved when the run stops there


def _cases_soft_injection(quick):
    q = FIG2D_SOFT_INJECTION_QUICK if quick else FIG2D_SOFT_INJECTION
    case = lambda name, cells, **s: Case(name, "soft-injection", s, cells=cells, t_end=_SOFT_TIMES[-1],
                                         times=_SOFT_TIMES, precision="single")
    cases = [case("undamaged", q["cells"], rate=q["rate"], Gamma2=1e-6),
             case("damaged", q["damaged_cells"], rate=q["rate"], Theta=1e-4)]
    for k, (D, vs) in enumerate(q["stiffness"]):
        for rate in q["rates"] + (q["large_rates"] if k == 0 else ()):
            cases.append(case(f"D={D:g},varsigma={vs:g},rate={rate:g}", q["rate_cells"], rate=rate, D=D, varsigma=vs,
                              Gamma2=1e-6))
    return cases


def _soft_profiles(r):
    """(radius, phi, u_r, u_theta, mu - mu at the outer wall, d, sigma_r, sigma_t) of the last
    snapshot, per cell."""
    x = r.x
    rad = np.hypot(x[:, 0], x[:, 1])
    c, s = x[:, 0] / rad, x[:, 1] / rad
    last = lambda k: np.asarray(r[k][-1], float)
    ux, uy = last("u_x"), last("u_y")
    sxx, syy, sxy = last("sigma"), last("sigma_yy"), last("sigma_xy")
    mu = last("mu_l")
    return dict(r=rad, phi=last("phi"), u=ux * c + uy * s, u_theta=uy * c - ux * s, p=mu - mu[np.argmax(rad)],
                d=last("d"), sigma_r=sxx * c * c + 2 * sxy * c * s + syy * s * s,
                sigma_t=sxx * s * s - 2 * sxy * c * s + syy * c * c)


def _soft_reference(r, damaged):
    from ..analysis import radial
    p = Parameters(**r.meta["parameters"])
    o = r.meta["options"]
    return radial.solve(p, o["rate"], o["inner_radius"], o["outer_radius"], inner="free" if damaged else "fixed",
                        damaged=damaged)


def _soft_errors(prof, ref, beyond):
    """Largest differences from the radial solution over the cells beyond radius ``beyond``."""
    m = prof["r"] > beyond
    at = ref.at(prof["r"][m])
    at["p"] = at["p"] - ref.at(np.array([np.max(prof["r"])]))["p"][0]   # both relative to the outer cells
    return {k: float(np.max(np.abs(prof[k][m] - at[k]))) for k in ("phi", "u", "p")}


def _plot_soft_injection(results, png):
    import matplotlib.pyplot as plt
    runs = {"undamaged": results["undamaged"], "damaged": results["damaged"]}
    profiles = {n: _soft_profiles(r) for n, r in runs.items()}
    refs = {n: _soft_reference(r, n == "damaged") for n, r in runs.items()}
    a = runs["undamaged"].meta["options"]["inner_radius"]
    ring = {n: a + (r.meta["options"]["outer_radius"] - a) / r.meta["cells"][0] for n, r in runs.items()}
    fig = plt.figure(figsize=(13.0, 8.2))
    grid = fig.add_gridspec(2, 4, height_ratios=(1.0, 1.0))
    summary = {"cases": {}}
    hoop = np.max(np.abs(profiles["undamaged"]["sigma_t"]))
    for j, (n, field, label, kw) in enumerate((
            ("undamaged", "phi", r"$\phi$, damage off", dict(cmap="viridis")),
            ("damaged", "phi", r"$\phi$, damage on (inner ring: cavity)", dict(cmap="viridis")),
            ("damaged", "d", "damage d, damage on", dict(cmap="magma", vmin=0, vmax=1)),
            ("undamaged", "sigma_t", r"hoop stress $\sigma'_\theta$, damage off",
             dict(cmap="RdBu_r", vmin=-hoop, vmax=hoop)))):
        ax = fig.add_subplot(grid[0, j])
        art = draw_cells(ax, runs[n].geometry, profiles[n][field], **kw)
        fig.colorbar(art, ax=ax, shrink=0.8)
        ax.set_title(f"{label}\n{runs[n].meta['cells'][0]} x {runs[n].meta['cells'][1]} cells, t = {runs[n].t[-1]:.3g} "
                     f"({runs[n].meta['status']})", fontsize=8)
        ax.set(xticks=[], yticks=[])
    for j, (field, label) in enumerate((("phi", r"porosity $\phi$"), ("u", "radial displacement u"),
                                         ("sigma", r"effective stresses $\sigma'_r$, $\sigma'_\theta$"))):
        ax = fig.add_subplot(grid[1, j])
        for n, colour in (("undamaged", "C0"), ("damaged", "C3")):
            pr, ref = profiles[n], refs[n]
            rr = np.linspace(max(ref.edge, a), ref.outer_radius, 400)
            at = ref.at(rr)
            keys = ("sigma_r", "sigma_t") if field == "sigma" else (field,)
            ray = slice(0, runs[n].meta["cells"][0])   # the first sector's cells, inner to outer
            for k, ls in zip(keys, ("-", "--")):
                ax.plot(pr["r"][ray], pr[k][ray], "o", color=colour, ms=2.5, mfc="none")
                ax.plot(rr, at[k], ls, color=colour, lw=1, label=f"{n}: radial solution" + (f" ({k})" if field == "sigma" else ""))
        ax.set(xlabel="r", ylabel=label)
        ax.legend(fontsize=6)
    for n in runs:
        r, pr = runs[n], profiles[n]
        summary["cases"][n] = dict(cells=r.meta["cells"], status=r.meta["status"], t_steady=float(r.t[-1]),
                                   steps=r.meta["stats"]["steps"], sweeps=r.meta["stats"]["sweeps"],
                                   wall_time=r.meta["wall_time"], edge=refs[n].edge,
                                   errors=_soft_errors(pr, refs[n], DAMAGED_BEYOND if n == "damaged" else 0.0),
                                   u_max=float(np.max(np.abs(pr["u"]))), u_theta_max=float(np.max(np.abs(pr["u_theta"]))),
                                   d_min_inside_09=float(np.min(pr["d"][pr["r"] < 0.9])),
                                   hoop_tension_max_inside_09=float(np.max(pr["sigma_t"][pr["r"] < 0.9])),
                                   radial_min=float(np.min(pr["sigma_r"])),
                                   first_ring_phi=float(np.mean(pr["phi"][pr["r"] < ring[n]])))
    # the rate sweep: the largest relative error of u and of p over the annulus against the rate
    ax = fig.add_subplot(grid[1, 3])
    summary["rates"] = {}
    for name, r in results.items():
        if not name.startswith("D="):
            continue
        pr = _soft_profiles(r)
        ref = _soft_reference(r, False)
        err = _soft_errors(pr, ref, 0.0)
        full = ref.profiles()
        summary["rates"][name] = dict(rate=r.meta["options"]["rate"], D=r.meta["parameters"]["D"],
                                      varsigma=r.meta["parameters"]["varsigma"], cells=r.meta["cells"],
                                      u_rel=err["u"] / float(np.max(np.abs(full["u"]))),
                                      p_rel=err["p"] / float(np.ptp(full["p"])), phi=err["phi"],
                                      phi_range=[float(full["phi"].min()), float(full["phi"].max())],
                                      J_range=[float(full["J"].min()), float(full["J"].max())],
                                      u_max=float(np.max(np.abs(full["u"]))), status=r.meta["status"])
    for (D, vs), marker in zip(sorted({(v["D"], v["varsigma"]) for v in summary["rates"].values()}, reverse=True), "os"):
        rows = sorted((v for v in summary["rates"].values() if (v["D"], v["varsigma"]) == (D, vs)), key=lambda v: v["rate"])
        q = [v["rate"] for v in rows]
        ax.loglog(q, [v["u_rel"] for v in rows], marker + "-", color="C0", ms=4, label=rf"u, D = {D:g}, $\varsigma$ = {vs:g}")
        ax.loglog(q, [v["p_rel"] for v in rows], marker + "--", color="C1", ms=4, label=rf"p, D = {D:g}, $\varsigma$ = {vs:g}")
    cells = next(iter(summary["rates"].values()))["cells"] if summary["rates"] else None
    rates = sorted({v["rate"] for v in summary["rates"].values()})
    ax.set_xticks(rates, [f"{q:g}" for q in rates], minor=False)
    ax.set_xticks([], minor=True)
    ax.set(xlabel="injection rate q", ylabel="max |FV - radial| / its range",
           title=f"damage off, {cells[0]} x {cells[1]} cells" if cells else "")
    ax.legend(fontsize=6)
    p = runs["damaged"].meta["parameters"]
    fig.suptitle(rf"Liquid injected through the inner wall of a soft annulus (2D solid, plane strain), q = "
                 rf"{runs['undamaged'].meta['options']['rate']:g}, $\phi_0$ = {p['phi0']:g}, D = {p['D']:g}, "
                 rf"$\varsigma$ = {p['varsigma']:g}; damage on: $\Theta$ = {p['Theta']:g}, $\kappa_c$ = {p['kappa_c']:g}"
                 "\nmarkers: the finite-volume steady state (cells along one ray); lines: the axisymmetric "
                 "sharp solution (analysis/radial.py). Not a thesis figure (docs/model-2d.md)", fontsize=8)
    fig.subplots_adjust(wspace=0.4, hspace=0.25, top=0.9, left=0.06, right=0.96, bottom=0.07)
    save(fig, png, tight=False)
    return summary


register(
    Figure("fig2d_soft_injection", 6, "Liquid injected into a soft annulus, the 2D solid to steady state: porosity, "
           "damage and stresses in the plane; radial profiles against the axisymmetric large-deformation solution, "
           "with the damage off and on; the error over injection rates 0.02-0.5 at D = 2 and 0.5, and at D = 2 up to "
           "3.5 (the largest steady rate with the held wall is 4.21)",
           _cases_soft_injection, _plot_soft_injection),
)
