"""``footfall view``: open a walk in the browser viewer, or write it as one self-contained page.

    footfall view recording.mcap                       # serve it at http://127.0.0.1:8080/
    footfall view plan.json frames.json                # the outputs of `footfall plan`
    footfall view --scenario upstairs                  # plan + animate here, pick others in the page
    footfall view --static out.html recording.mcap     # a page that opens with no server
    footfall view --static out.html plan.json frames.json
    footfall view recording.mcap --static              # writes recording.html beside it
"""

from __future__ import annotations

import pathlib
import signal
import threading

from footfall.errors import ConfigError

NAMED_AFTER_INPUT = False  # --static without OUT (not a str: argparse would type-convert it)


def configure(parser) -> None:
    parser.add_argument("inputs", nargs="*", metavar="FILE",
                        help="recording.mcap, or plan.json frames.json")
    parser.add_argument("--scenario", metavar="NAME",
                        help="plan and animate a scenario of config/terrains/ in this process")
    parser.add_argument("--static", metavar="OUT.html", type=pathlib.Path, nargs="?",
                        const=NAMED_AFTER_INPUT,
                        help="write a self-contained page instead of serving (no OUT: the "
                             "input's name with .html, or SCENARIO.html)")
    parser.add_argument("--agent", help="which agent (default: the first with frames)")
    parser.add_argument("--fps", type=float, default=30.0, help="frame rate of a static page")
    parser.add_argument("--host", default="127.0.0.1", help="bind address (default loopback)")
    parser.add_argument("--port", type=int, default=8080, help="HTTP/websocket port (0 = any)")


def _check_inputs(args) -> list[pathlib.Path]:
    paths = [pathlib.Path(p) for p in args.inputs]
    if args.scenario is not None:
        if paths:
            raise ConfigError("give files or --scenario, not both")
        return []
    for p in paths:
        if not p.is_file():
            raise ConfigError(f"{p}: no such file")
    kinds = [p.suffix.lower() for p in paths]
    if kinds == [".mcap"] or kinds == [".json", ".json"]:
        return paths
    raise ConfigError("give one recording.mcap, or plan.json and frames.json (in that order), "
                      "or --scenario NAME")


def _load(paths: list[pathlib.Path], args):
    from footfall.viz.files import walk_from_files, walk_from_recording, walk_of_scenario
    if args.scenario is not None:
        return walk_of_scenario(args.scenario)
    if len(paths) == 1:
        return walk_from_recording(paths[0], agent=args.agent)
    return walk_from_files(*paths)


def _require_viser() -> None:
    try:
        import viser  # noqa: F401  (the optional [viz] extra)
    except ImportError:
        raise ConfigError("the viewer needs viser: pip install -e '.[viz]'") from None


def run(args) -> int:
    _require_viser()
    paths = _check_inputs(args)
    if not args.fps > 0:
        raise ConfigError(f"--fps must be > 0, got {args.fps}")
    if not 0 <= args.port <= 65535:
        raise ConfigError(f"--port must be in 0..65535, got {args.port}")
    if args.static is not None:
        from footfall.viz.static import write_walk_html
        if args.static is NAMED_AFTER_INPUT:
            args.static = (paths[-1].with_suffix(".html") if paths
                           else pathlib.Path(f"{args.scenario}.html"))
        if args.static.suffix.lower() not in (".html", ".htm"):
            raise ConfigError(f"--static: the page's name must end in .html, got {args.static} "
                              "(give OUT.html, or put --static after the inputs)")
        walk = _load(paths, args)
        out = write_walk_html(walk, args.static, fps=args.fps)
        print(f"wrote {out} ({out.stat().st_size / 1e6:.1f} MB, {len(walk.poses)} frames, "
              f"{len(walk.steps)} steps): open it in a browser, no server needed")
        return 0
    return _serve(paths, args)


def _show(viewer, walk) -> None:
    """Put one whole walk into the viewer and play it from its start."""
    viewer.set_terrain(walk.terrain_vertices_m, walk.terrain_faces)
    viewer.set_path(walk.agent, walk.path_xyz_m)
    viewer.set_steps(walk.agent, walk.steps)
    for pose in walk.poses:
        viewer.add_pose(walk.agent, pose)
    viewer.selected = walk.agent


def _serve(paths: list[pathlib.Path], args) -> int:
    from footfall.terrain.spec import scenario_names
    from footfall.viz.files import feed_recording, walk_of_scenario
    from footfall.viz.viewer import Viewer

    def pick(name: str) -> None:
        # The page's scenario picker: plan + animate here, replacing the walk on screen.
        try:
            walk = walk_of_scenario(name)
        except ConfigError as exc:
            print(f"footfall view: {exc}", flush=True)
            return
        viewer.clear_agent(walk.agent)
        _show(viewer, walk)
        viewer.replay_from_start()

    viewer = Viewer(host=args.host, port=args.port, scenarios=scenario_names(), on_scenario=pick)
    viewer.playback.loop = True     # a finished walk plays round and round
    try:
        if len(paths) == 1:
            feed_recording(paths[0], viewer)
        else:
            _show(viewer, _load(paths, args))
        if args.agent:
            viewer.selected = args.agent
        viewer.replay_from_start()
        viewer.start()
        print(f"footfall view: http://{args.host}:{viewer.port}/ (Ctrl-C to stop)", flush=True)
        stop = threading.Event()
        signal.signal(signal.SIGTERM, lambda *_: stop.set())
        stop.wait()
    finally:
        viewer.close()
    return 0
