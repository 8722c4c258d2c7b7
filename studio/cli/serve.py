"""`ixi-studio serve`: the studio service, the editor and the robot link in one process."""

from __future__ import annotations

import ipaddress
import webbrowser
from pathlib import Path
from typing import Any

import click
import uvicorn
from click.core import ParameterSource

from engine.control import DEFAULT_PLANT, PLANTS
from studio.api import create_app
from studio.cli.common import REFERENCE_HINT, CliError, geometry_of, library_option
from studio.robot.cfirmware import CFirmwareError
from studio.robot.control import TWIN, RobotControl
from studio.robot.twin import FIRMWARE_KINDS, FirmwareKind
from studio.robot_file import default_calibrations
from studio.service import Studio
from studio.sites import SitePolicy
from studio.wiring import Built, build_studio


class _EditorPart:
    """The viser editor as a part of the app's lifespan. It prints its URL once started: viser
    moves to the next free port when the asked one is taken."""

    def __init__(
        self,
        studio: Studio,
        robot: RobotControl | None,
        host: str,
        port: int,
        sites: SitePolicy,
        api_url: str | None,
    ) -> None:
        from studio.editor.app import Editor  # viser only when the editor is wanted
        from studio.editor_robot import EditorRobot

        linked = None if robot is None else EditorRobot(robot)
        self.editor = Editor(
            studio, host=host, port=port, robot=linked, sites=sites, api_url=api_url
        )
        self.app: Any = None

    def start(self) -> None:
        self.editor.start()
        if self.app is not None:
            self.app.state.editor_url = self.url
        click.echo(f"  editor        {self.url}")

    def close(self) -> None:
        self.editor.stop()

    @property
    def url(self) -> str:
        return str(self.editor.url)


class _Farewell:
    """The first part started, so the last closed: says that everything shut down in order."""

    def start(self) -> None:
        pass

    def close(self) -> None:
        click.echo("Robot stopped, editor and link closed: IXI Motion Studio is done.")


def _loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


@click.command("serve")
@click.option("--robot", "robot_url", default=TWIN, show_default=True,
              help="'twin' (a simulated robot, in the robot's own process), a serial device, "
                   "socket://host:port, or 'none'.")  # fmt: skip
@click.option("--host", default="127.0.0.1", show_default=True, help="Address to bind.")
@click.option("--port", default=8000, show_default=True, help="The API's and landing page's port.")
@click.option("--editor-port", default=8080, show_default=True, help="The 3D editor's port.")
@click.option("--no-editor", is_flag=True, help="Serve the API only.")
@library_option
@click.option("--token", envvar="IXI_STUDIO_TOKEN",
              help="Require 'Authorization: Bearer TOKEN' on every request (needed to bind "
                   "anything but loopback). Also read from $IXI_STUDIO_TOKEN.")  # fmt: skip
@click.option(
    "--cors-origin",
    "cors_origins",
    multiple=True,
    help="Allow pages on this origin to call the API (repeatable; none by default): every "
    "other site's page gets 403.",
)
@click.option(
    "--allow-host",
    "allow_hosts",
    multiple=True,
    metavar="NAME",
    help="Serve requests whose Host is NAME too (repeatable): loopback names and the bound "
    "address always are; any other name gets 403, against DNS rebinding.",
)
@click.option("--plant", type=click.Choice(PLANTS), default=DEFAULT_PLANT,
              show_default=True, help="The plant model of the reviews.")  # fmt: skip
@click.option("--firmware", "firmware_kind", type=click.Choice(sorted(FIRMWARE_KINDS)),
              default="c", show_default=True,
              help="The embedded twin's firmware: the C core (firmware/, built on first use) or "
                   "the Python reference. Left out, and the C core cannot be built or loaded, "
                   "the twin runs the reference, with a warning.")  # fmt: skip
@click.option("--calibrations", "calibrations_dir",
              type=click.Path(file_okay=False, path_type=Path),
              help="The robot calibrations folder: previews run on the connected robot's own "
                   "calibration from there [default: the user's data folder, "
                   "ixi-studio/calibrations].")  # fmt: skip
@click.option("--open", "open_browser", is_flag=True, help="Open the landing page in a browser.")
@click.pass_context
def serve(
    ctx: click.Context,
    robot_url: str,
    host: str,
    port: int,
    editor_port: int,
    no_editor: bool,
    library: Path,
    token: str | None,
    cors_origins: tuple[str, ...],
    allow_hosts: tuple[str, ...],
    plant: str,
    firmware_kind: FirmwareKind,
    calibrations_dir: Path | None,
    open_browser: bool,
) -> None:
    """Start the studio: the REST API and landing page, the 3D editor and the robot link.

    With no options it starts a twin of the robot, on the C firmware core, beside the link, in a
    process of their own, and connects to it. Ctrl-C or SIGTERM stops the robot first, then
    closes everything.
    """
    if not _loopback(host) and not token:
        raise CliError(
            f"--host {host} exposes the studio beyond this machine: give --token TOKEN (or "
            "$IXI_STUDIO_TOKEN) so that every request must carry it"
        )
    # The table loads from the cache, or builds in the background (~6 s).
    link = None if robot_url.lower() == "none" else robot_url
    calibrations = calibrations_dir or default_calibrations()
    built = _built(ctx, library, plant, link, firmware_kind, calibrations)
    studio, robot = built.studio, built.robot
    parts: list[Any] = [_Farewell()]
    editor = None
    if not no_editor:
        # The editor has no token check of its own: it stays on loopback whatever --host says.
        editor_sites = SitePolicy.for_bind("127.0.0.1", allow_hosts)
        # The curve editor's link: its page calls the API, which a token would refuse.
        api_url = None if token else f"http://{_shown(host)}:{port}"
        editor = _EditorPart(studio, robot, "127.0.0.1", editor_port, editor_sites, api_url)
        parts.append(editor)
    sites = SitePolicy.for_bind(host, allow_hosts, cors_origins)
    app = create_app(studio, robot=robot, parts=parts, token=token, cors_origins=cors_origins,
                     sites=sites)  # fmt: skip
    if editor is not None:
        editor.app = app
    url = f"http://{_shown(host)}:{port}"
    click.echo(f"IXI Motion Studio, library {library.resolve()}, robot {_robot_line(built)}")
    click.echo(f"  landing page  {url}/")
    click.echo(f"  API docs      {url}/docs")
    if editor is not None and not _loopback(host):
        click.echo("  (the editor stays on 127.0.0.1: it has no token check of its own)")
    click.echo("Ctrl-C stops the robot and the studio.")
    if open_browser:
        webbrowser.open(f"{url}/")
    config = uvicorn.Config(app, host=host, port=port, log_level="warning", lifespan="on")
    uvicorn.Server(config).run()


def _built(
    ctx: click.Context,
    library: Path,
    plant: str,
    link: str | None,
    firmware: FirmwareKind,
    calibrations: Path,
) -> Built:
    """The studio `serve` runs. A C core asked for by ``--firmware c`` that cannot run is an
    error; the default falls back to the Python reference, warning loudly."""
    fallback = ctx.get_parameter_source("firmware_kind") is ParameterSource.DEFAULT
    try:
        built = build_studio(library, geometry_of(ctx), plant=plant, table="build", robot=link,
                             firmware=firmware, fallback=fallback,
                             calibrations=calibrations)  # fmt: skip
    except CFirmwareError as error:
        raise CliError(f"--firmware c: {error}; {REFERENCE_HINT}") from None
    if built.warning is not None:
        click.secho(f"WARNING: {built.warning}\n  (--firmware python runs the reference "
                    "without this warning)", fg="yellow", bold=True, err=True)  # fmt: skip
    return built


def _robot_line(built: Built) -> str:
    """The robot as the banner names it: the embedded twin with the firmware it runs."""
    robot = built.robot
    if robot is None:
        return "none"
    if robot.initial_url != TWIN or robot.twin_config is None:
        return str(robot.initial_url)
    kind = robot.twin_config.firmware_kind
    return f"twin ({'the C firmware core' if kind == 'c' else 'the Python reference firmware'})"


def _shown(host: str) -> str:
    return "127.0.0.1" if host in ("0.0.0.0", "::") else host
