"""cavities: run a scene, make or re-plot a thesis figure, or ask a quick calculator.

Commands: list, run, study, movie, figure, replot, stability, reduced, toy, coexistence
(``cavities COMMAND --help`` for each).

FiPy inspects ``sys.argv`` for its own flags (``--petsc``, ``--inline``,
``--cache``, ...) when it is imported.  This module parses our arguments first
and imports FiPy with a clean ``sys.argv``, so no value of ours can select a
FiPy solver or option by accident.
"""
from __future__ import annotations

import argparse
import json
import os
import sys

from .cli_options import (add_figure_options, add_scheduler_option, default_figures_dir, out_help,
                          parse_value as _value)
from .fipy_env import import_fipy_cleanly
from .parameters import ParameterError
from .results import jsonable

#: FiPy's own command-line flags (fipy/tools/parser.py, fipy/solvers, fipy/tools/inline.py)
FIPY_FLAGS = ("--petsc", "--trilinos", "--scipy", "--pyamgx", "--inline", "--cache", "--no-cache",
              "--lsmlib", "--skfmm")


def _set_pairs(pairs):
    out = {}
    for pair in pairs or []:
        if "=" not in pair:
            raise ParameterError(f"--set expects NAME=VALUE, got {pair!r}")
        k, v = pair.split("=", 1)
        out[k.strip()] = _value(v)
    return out


def _times(text):
    if text is None:
        return None
    try:
        return tuple(float(t) for t in text.split(","))
    except ValueError:
        raise ParameterError(f"--times expects comma-separated numbers, got {text!r}") from None


def _cells(text):
    """``--cells``: N (a 1D mesh) or NXxNY (a 2D grid of NX by NY square cells)."""
    if text is None:
        return None
    parts = text.lower().split("x")
    try:
        values = [int(p) for p in parts]
    except ValueError:
        raise ParameterError(f"--cells expects N or NXxNY (whole numbers), got {text!r}") from None
    if len(values) == 1:
        return values[0]
    if len(values) == 2:
        return tuple(values)
    raise ParameterError(f"--cells expects N or NXxNY (whole numbers), got {text!r}")


EPILOG = """examples:
  cavities list
  cavities run gas-liquid --cells 400 --t-end 0.01 --out run/gl
  cavities run formation --set D=1 chi_gs=2 --out run/f --checkpoint run/f.ckpt.npz
  cavities figure fig2_5
  cavities stability --preset fig3_1 --set D=1.5 --json"""


STUDY_EPILOG = """examples:
  cavities study formation --grid D=0.5,1,2 chi_gs=1:4:4 --cells 200 --t-end 0.05 --out study/f
  cavities study gas-liquid --grid phi_g0=0.3:0.7:5 --repeat 3 --t-end 0.01 --out study/gl
  cavities study formation --grid D=0.5,1 --scheduler local:2 --out study/f2

Every case is checked before any work; finished cases are reused (same settings) and an
interrupted study continues where it stopped when started again."""


def build_parser():
    ap = argparse.ArgumentParser(prog="cavities", description=__doc__.splitlines()[0],
                                 epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")
    sub.add_parser("list", help="scenes (with the parameters and options each uses), parameters, presets, figures")
    r = sub.add_parser("run", help="run a scene and save result.npz/result.json")
    r.add_argument("scene", help="a scene name (cavities list)")
    r.add_argument("--preset", help="the parameters and options of a thesis figure (default: the scene's own; "
                   "cavities list)")
    r.add_argument("--set", nargs="*", action="extend", default=[], metavar="NAME=VALUE",
                   help="parameters (thesis symbols: D=1 chi_gs=2; Gamma sets Gamma1 = Gamma2 = Gamma3) and "
                        "scene options (seed=3, time_rtol=0.01); repeatable; a parameter the scene does not use "
                        "is refused")
    r.add_argument("--cells", metavar="N|NXxNY", help="resolution: N cells (1D) or NXxNY (a 2D grid, "
                   "for the scenes that run in 2D: cavities list)")
    r.add_argument("--mesh", metavar="FILE", help="a 2D mesh file (Gmsh .msh 2.2/4.1 or any format meshio reads) "
                   "instead of --cells, for the scenes that take one (cavities list)")
    r.add_argument("--t-end", type=float, metavar="T",
                   help="end time (default: the scene's, or the last of --times when only --times is given)")
    r.add_argument("--times", metavar="T1,T2,...",
                   help="comma-separated snapshot times, e.g. 0,0.1,0.2 (default: the scene's, up to the end time)")
    r.add_argument("--out", default="run", metavar="DIR",
                   help="folder of result.npz and result.json (default: ./run); a folder that holds another "
                        "run's results is refused unless --overwrite")
    r.add_argument("--overwrite", action="store_true",
                   help="replace another run's results in --out (its result.*, movie.gif are removed first)")
    r.add_argument("--format", choices=("npz", "xdmf"), default="npz",
                   help="xdmf: also result.xdmf + result.h5, a time series for ParaView (default: npz only)")
    r.add_argument("--solver", help="linear solver: lu (the 1D default), lu-symmetric (the 2D default below 100x100 cells) or "
                   "schur-amg (GMRES + AMG for Cahn-Hilliard pairs; the 2D default from 100x100 cells)")
    r.add_argument("--solver-rtol", type=float, metavar="RTOL",
                   help="schur-amg: GMRES's tolerance relative to the right-hand side (default 1e-8)")
    r.add_argument("--precision", choices=("double", "single"), default="double",
                   help="storage precision of the fields in result.npz (single: float32)")
    r.add_argument("--checkpoint", metavar="FILE",
                   help="checkpoint file (.npz), written every 30 s and when the run ends, fails or is interrupted")
    r.add_argument("--resume", action="store_true",
                   help="continue from --checkpoint if it exists (it must be this run's: same scene, parameters, "
                        "options, cells; a later --t-end is allowed); the result is the whole run")
    r.add_argument("--quiet", action="store_true", help="no progress line")
    r.add_argument("--movie", nargs="?", const="", metavar="FIELD",
                   help="2D runs: also write <out>/movie.gif of FIELD's snapshots (default: the first field)")
    mv = sub.add_parser("movie", help="an animated GIF of a saved 2D run's snapshots")
    mv.add_argument("run", help="the run's folder (result.npz, result.json)")
    mv.add_argument("--field", help="the field to show (default: the first)")
    mv.add_argument("--out", help="the GIF (default <run>/movie.gif)")
    mv.add_argument("--fps", type=float, default=4.0, help="frames per second (default 4)")
    st = sub.add_parser("study", help="a parameter study: a scene over a grid of parameters, cached and resumable, "
                        "into study.csv and study.png", formatter_class=argparse.RawDescriptionHelpFormatter,
                        epilog=STUDY_EPILOG)
    st.add_argument("scene", help="a scene name (cavities list)")
    st.add_argument("--grid", nargs="+", action="extend", default=[], metavar="NAME=VALUES", required=True,
                    help="an axis of the grid: NAME=v1,v2,... or NAME=start:stop:num (evenly spaced) or "
                         "NAME=start:stop:num:log; NAME a parameter or scene option; the cases are the "
                         "Cartesian product of the axes")
    st.add_argument("--set", nargs="*", action="extend", default=[], metavar="NAME=VALUE",
                    help="fixed parameters and scene options of every case (as for cavities run)")
    st.add_argument("--preset", help="the parameters and options of a thesis figure (default: the scene's own)")
    st.add_argument("--cells", metavar="N|NXxNY", help="resolution of every case (default: the scene's)")
    st.add_argument("--t-end", type=float, metavar="T", help="end time of every case (default: the scene's)")
    st.add_argument("--times", metavar="T1,T2,...", help="comma-separated snapshot times (default: the scene's)")
    st.add_argument("--repeat", type=int, metavar="N",
                    help="N realisations of every grid point, seeds --seed-from ... --seed-from + N - 1 "
                         "(scenes with a seed option)")
    st.add_argument("--seed-from", type=int, default=0, metavar="K", help="the first seed of --repeat (default 0)")
    st.add_argument("--out", default="study", metavar="DIR",
                    help="folder of the cases, study.json, study.csv and study.png (default: ./study); "
                         "a folder holding another study is refused unless --overwrite")
    st.add_argument("--overwrite", action="store_true",
                    help="recompute the cases of another study in --out")
    st.add_argument("--retry-failed", action="store_true",
                    help="rerun cases saved as failed (default: report them again)")
    st.add_argument("--precision", choices=("double", "single"), default="double",
                    help="storage precision of the cases' fields (single: float32)")
    st.add_argument("--workers", type=int, metavar="N",
                    help="processes of the local pool (default: one per core, at most one per case)")
    add_scheduler_option(st)
    st.add_argument("--quiet", action="store_true", help="no progress lines")
    f = sub.add_parser("figure", help="compute (if needed) and plot a thesis figure")
    f.add_argument("id", help="a figure id (cavities list)")
    add_figure_options(f)
    p = sub.add_parser("replot", help="re-plot a figure from its saved data only")
    p.add_argument("id", help="a figure id (cavities list)")
    p.add_argument("--quick", action="store_true", help="the low-resolution preview's data, in <out>/quick/")
    p.add_argument("--out", default=default_figures_dir(), help=out_help(default_figures_dir()))
    p.add_argument("--format", nargs="+", default=[], metavar="FMT",
                   help="also write the figure as pdf and/or svg (the PNG is always written)")
    calculators = {
        "stability": "linear stability of the homogeneous state (§3.2): k*, s*, band, pi/k*",
        "reduced": "equilibria of the reduced model (§3.3): global and local minima "
                   "(settings phi_s_bar, phi_g_bar, phi_l_b)",
        "toy": "toy model of collapse (§4.3.1, §5.3): delta_1, delta_2, sigma_plat "
               "(settings M, p_ce, delta_g0, phi0, C, tau, J)",
        "coexistence": "three-state coexistence of the collapse plateau (§4.1.2): sigma_plat, "
                       "S_g bar and the uninvaded, invaded and cavity states",
    }
    for name, text in calculators.items():
        c = sub.add_parser(name, help=text)
        c.add_argument("--preset", help="the parameters of a thesis figure (cavities list)")
        c.add_argument("--set", nargs="*", action="extend", default=[], metavar="NAME=VALUE",
                       help="parameters and the calculator's settings")
        c.add_argument("--json", action="store_true", help="print one JSON object")
    return ap


def _calculator(name, preset_name, set_values):
    """Run one of the quick calculators; parameters and settings share ``--set``."""
    from . import parameters
    params, _ = parameters.preset(preset_name or ("fig4_2" if name in ("toy", "coexistence") else "fig3_1"))
    names = set(parameters.names()) | {"Gamma"}
    settings = {k: v for k, v in set_values.items() if k not in names}
    params = params.replace(**{k: v for k, v in set_values.items() if k in names})
    if name in ("stability", "coexistence") and settings:
        raise ParameterError(f"unknown parameter(s) {sorted(settings)} for {name!r}; "
                             f"known: {', '.join(parameters.names())}")
    if name == "stability":
        from .analysis import stability
        return stability.calculate(params)
    if name == "coexistence":
        from .analysis import coexistence
        return coexistence.calculate(params)
    if name == "reduced":
        from .analysis import reduced
        return reduced.calculate(params, settings)
    from .analysis import toy
    if "phi0" in set_values or preset_name:
        settings.setdefault("phi0", params.phi0)
    return toy.calculate(settings)


def _list():
    from . import figures, parameters, scenes
    print("scenes:")
    for s in scenes.SCENES.values():
        print(f"  {s.name:18s} {s.description}  [{s.equations}; preset {s.preset}; cells {s.cells}; "
              f"t_end {s.t_end:g}; {' or '.join(f'{d}D' for d in s.dims)}{'; --mesh FILE' if s.mesh_files else ''}]")
        used = s.parameters_used(scenes.setup(s.name)[2])
        print(f"      parameters it uses (with its preset's options): {', '.join(used)}")
        for k, o in s.options.items():
            print(f"      {k:16s} default {o.default!r:8}  range {o.allowed if o.allowed else 'any'}  {o.doc}")
    print("parameters (--set NAME=VALUE; Gamma sets Gamma1 = Gamma2 = Gamma3; a scene refuses those it does not use):")
    for k, (doc, rng, default) in parameters.describe().items():
        print(f"  {k:10s} default {default:<8g} range {rng:22s} {doc}")
    print("presets:", ", ".join(parameters.PRESETS))
    print("figures:", ", ".join(figures.FIGURES))


def _movie(result, field, path, fps=4.0, asked_by="--movie"):
    """Write ``path`` (a GIF of ``field``), or raise ParameterError naming what is wrong
    (``asked_by``: the option or command that asked for it)."""
    from .figures.fields2d import write_movie
    if result.x.ndim != 2:
        raise ParameterError(f"{asked_by} needs a 2D run (cells NXxNY or a mesh file); this run is 1D")
    if field is not None and field not in result.fields:
        raise ParameterError(f"field = {field!r} is not a field of this run; allowed: {', '.join(result.fields)}")
    if not fps > 0:
        raise ParameterError(f"fps = {fps!r} is outside the allowed range (0, inf)")
    return write_movie(result, path, field, fps=fps)


def _no_workers_with_scheduler(args):
    if args.workers is not None and args.scheduler is not None:
        raise ParameterError("--workers and --scheduler exclude each other (local:N sets the workers of a "
                             "local Dask cluster)")
    if args.workers is not None and args.workers < 1:
        raise ParameterError(f"--workers {args.workers} is outside the allowed range: a whole number >= 1")


def main(argv=None):
    args = build_parser().parse_args(argv)
    if args.command in ("stability", "reduced", "toy", "coexistence"):  # no FiPy needed
        try:
            out = _calculator(args.command, args.preset, _set_pairs(args.set))
        except ParameterError as err:
            print(f"cavities: error: {err}", file=sys.stderr)
            return 2
        if args.json:
            print(json.dumps(jsonable(out)))
        else:
            for k, v in out.items():
                print(f"{k:14s} {v}")
        return 0
    import_fipy_cleanly()
    try:
        if args.command == "list":
            _list()
        elif args.command == "run":
            from . import runner
            if args.resume and not args.checkpoint:
                raise ParameterError("--resume needs --checkpoint FILE (the checkpoint to continue from)")
            res = runner.run(args.scene, preset=args.preset, set_values=_set_pairs(args.set),
                             cells=_cells(args.cells), t_end=args.t_end, times=_times(args.times),
                             out=args.out, fmt=args.format, precision=args.precision, progress=not args.quiet,
                             checkpoint=args.checkpoint, resume=args.resume, solver=args.solver,
                             mesh=args.mesh, solver_rtol=args.solver_rtol, overwrite=args.overwrite)
            m = res.meta
            summary = {"out": args.out, "status": m["status"], "t_reached": m["t_reached"],
                       "wall_time": round(m["wall_time"], 3), **m["stats"]}
            if args.movie is not None:
                summary["movie"] = _movie(res, args.movie or None, os.path.join(args.out, "movie.gif"))
            print(json.dumps(summary))
        elif args.command == "movie":
            from .results import Result
            if not all(os.path.isfile(os.path.join(args.run, f)) for f in ("result.npz", "result.json")):
                raise ParameterError(f"run = {args.run!r} is not a run's folder: it holds no result.npz and "
                                     "result.json (cavities run ... --out DIR writes them)")
            res = Result.load(args.run)
            print(_movie(res, args.field, args.out or os.path.join(args.run, "movie.gif"), args.fps,
                         asked_by="cavities movie"))
        elif args.command == "study":
            from . import study
            from .sweep import scheduler_executor
            _no_workers_with_scheduler(args)
            grid = study.parse_grid(args.grid)
            with scheduler_executor(args.scheduler) as executor:
                rows = study.run_study(args.scene, grid, args.out, set_values=_set_pairs(args.set),
                                       preset=args.preset, cells=_cells(args.cells), t_end=args.t_end,
                                       times=_times(args.times), repeat=args.repeat, seed_from=args.seed_from,
                                       executor=executor, workers=args.workers, progress=not args.quiet,
                                       retry_failed=args.retry_failed, overwrite=args.overwrite,
                                       precision=args.precision)
            print(study.summary_line(rows, args.out))
        elif args.command == "figure":
            from . import figures
            from .sweep import scheduler_executor
            _no_workers_with_scheduler(args)
            with scheduler_executor(args.scheduler) as executor:
                print(figures.make(args.id, args.out, quick=args.quick, progress=not args.quiet,
                                   cases=args.cases, workers=args.workers, formats=args.format,
                                   executor=executor))
        elif args.command == "replot":
            from . import figures
            base = os.path.join(args.out, "quick") if args.quick else args.out
            print(figures.replot(args.id, base, quick=args.quick, formats=args.format))
    except ParameterError as err:
        print(f"cavities: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as err:  # Ctrl-C, SIGINT, SIGTERM: the run saved what it had
        print(f"cavities: {err or 'interrupted'}", file=sys.stderr)
        return 128 + int(getattr(err, "signal", 2))
    except RuntimeError as err:
        print(f"cavities: run failed: {err}", file=sys.stderr)
        return 3
    return 0


if __name__ == "__main__":
    sys.exit(main())
