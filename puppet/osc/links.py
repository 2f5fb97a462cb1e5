"""The show's links to other show software, as `puppet live` and `puppet play` open them
from their options: --osc-out, --vmc-out, --control (and the show control that arrives on
the port of --device osc:PORT). Each link is a LiveShow hook."""
from __future__ import annotations

import argparse
import time

from puppet.errors import UserError

OSC_OUT_HELP = ("send every pose as an OSC bundle to HOST:PORT (at the device's rate; "
                "repeatable): /puppet/joint/<name> <degrees>, /puppet/t <seconds> and "
                "/puppet/swap/<set> <shape>")
VMC_OUT_HELP = "send the pose to a 3D avatar by the VMC protocol (VSeeFace, VNyan, Warudo; port 39539 by default; repeatable)"
CONTROL_HELP = ("listen for show control on [HOST:]PORT (127.0.0.1 unless a host is named): "
                "/puppet/record, /puppet/marker, /puppet/pause, /puppet/character")


def _endpoint(default_host, default_port, what):
    def parse(text: str):
        from devices.osc_net import parse_endpoint

        try:
            return parse_endpoint(text, default_host, default_port)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(f"{what}, not {text!r}: {exc}") from None
    return parse


def add_show_options(parser) -> None:
    from puppet.osc import VMC_PORT

    parser.add_argument("--osc-out", action="append", default=[], metavar="HOST:PORT",
                        type=_endpoint(None, None, "expected HOST:PORT"), help=OSC_OUT_HELP)
    parser.add_argument("--vmc-out", action="append", default=[], metavar="HOST[:PORT]",
                        type=_endpoint(None, VMC_PORT, "expected HOST or HOST:PORT"),
                        help=VMC_OUT_HELP)
    parser.add_argument("--control", metavar="[HOST:]PORT",
                        type=_endpoint("127.0.0.1", None, "expected PORT or HOST:PORT"),
                        help=CONTROL_HELP)


class PoseLink:
    """An OscOut or VmcOut fed where the recorder is fed: the reader thread, every sample, when
    the input has one; else the render loop's pose, every frame (the mouse)."""

    def __init__(self, out, drive, where: str, character=None) -> None:
        self.out, self.where, self.character = out, where, character
        self.reader = drive.reader
        if self.reader is not None:
            self.reader.taps.append(out.tap)

    def before_frame(self, show) -> None:
        """After a switch of character (or a tweak, which makes a new one): the mouse poses
        its joints; VMC takes its picture's rest offsets."""
        if show.character is self.character:
            return
        self.character = show.character
        if self.reader is None and show.character.joint_names != self.out.joints:
            self.out = self.out.renamed(show.character.joint_names)
        if hasattr(self.out, "set_character"):
            self.out.set_character(show.character)

    def shown(self, angles) -> None:
        if self.reader is None:
            self.out.pose(angles, time.monotonic())

    def hud_line(self) -> str:
        c = self.out.counters
        return f"{self.out.label} {self.where}: {c.sent} sent, {c.dropped} dropped"

    def close(self) -> None:
        if self.reader is not None and self.out.tap in self.reader.taps:
            self.reader.taps.remove(self.out.tap)
        self.out.close()


def _targets(endpoints, option: str):
    from puppet.osc.out import UdpTargets

    try:
        return UdpTargets(endpoints)
    except OSError as exc:              # socket.gaierror among them: a name that does not resolve
        names = " ".join(f"{h}:{p}" for h, p in endpoints)
        raise UserError(f"{option} {names}: cannot send there ({exc.strerror or exc})") from None


def open_links(args, drive, character) -> list:
    """The hooks the options ask for; `character` the one shown (whose joints the mouse poses).
    UserError or DeviceError (a port in use) when one cannot be opened: the caller closes
    those already open (close_links)."""
    links = []
    try:
        device_joints = drive.reader.joints if drive.reader is not None else character.joint_names
        for option, endpoints, make in (("--osc-out", args.osc_out, _osc_out),
                                        ("--vmc-out", args.vmc_out, _vmc_out)):
            if endpoints:
                out = make(_targets(endpoints, option), device_joints, character, drive.swaps)
                where = ", ".join(f"{h}:{p}" for h, p in endpoints)
                links.append(PoseLink(out, drive, where, character))
        control = _control(args, drive)
        if control is not None:
            links.append(control)
    except BaseException:
        close_links(links)
        raise
    return links


def _control(args, drive):
    """Show control, on --control and on the port of an osc device; None without either."""
    import sys

    # An osc device has imported its module; without one, no OSC is imported at all (a
    # tenth of a second of every other command's start)
    osc = sys.modules.get("devices.osc_source")
    device = drive.reader.source if drive.reader is not None else None
    if osc is None or not isinstance(device, osc.OscSource):
        device = None
    if args.control is None and device is None:
        return None
    from puppet.osc.control import ShowControl

    control = ShowControl()
    if device is not None:
        device.control = control.submit
    if args.control is not None and (device is None or args.control != (device.host, device.port)):
        try:
            control.listen(*args.control)          # DeviceError: the port is taken
        except BaseException:
            control.close()
            raise
    return control


def _osc_out(targets, joints, character, swaps=None):
    from puppet.osc.out import OscOut
    return OscOut(targets, joints, swaps=swaps, swap_specs=character.swaps.swaps)


def _vmc_out(targets, joints, character, swaps=None):
    from puppet.osc.vmc import VmcOut
    return VmcOut(targets, joints, character)


def close_links(links) -> None:
    for link in links:
        link.close()
