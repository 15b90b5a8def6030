"""The command line's checks that run before any work: output locations and extensions, flag
ranges, the device. Each failure is a UsageError, which `apak` reports as one line, exit 2.

Checking first means a mistyped output name fails at once, not after a pack of an hour, and
leaves nothing behind (no checkpoint, no partial file).
"""

from __future__ import annotations

import math
import os
import re

USD_EXTENSIONS = (".usda", ".usdc", ".usd")
# A packed stage may also go out as one usdz package; a scene is authored and edited, so not.
STAGE_EXTENSIONS = (*USD_EXTENSIONS, ".usdz")
# The file each writer of `apak render` makes, by the render keyword it goes in as: (flag, extensions).
RENDER_FILES = {
    "gif": ("--gif", (".gif",)),
    "mp4": ("--mp4", (".mp4",)),
    "strip": ("--strip", (".png",)),
    "envelopes": ("--envelopes", (".glb", ".ply")),
    "spacetime": ("--spacetime", (".png",)),
    "lottie": ("--lottie", (".json", ".lottie")),
    "svg_animated": ("--svg-animated", (".svg",)),
}
RENDER_FOLDERS = {"png": "--png", "exr": "--exr", "svg": "--svg"}


class UsageError(Exception):
    """A bad command line or output location: reported like a bad input."""


def _one_of(extensions: tuple[str, ...]) -> str:
    return extensions[0] if len(extensions) == 1 else ", ".join(extensions[:-1]) + " or " + extensions[-1]


def check_extension(path: str, flag: str, extensions: tuple[str, ...]) -> None:
    if not path.lower().endswith(extensions):
        raise UsageError(f"{path}: {flag} writes a {_one_of(extensions)} file")


def output_folder_ok(path: str, what: str) -> None:
    """The folder a file `path` goes in exists and is writable (pack -o, import-svg -o, check --json:
    these do not create folders, so a mistyped folder is caught rather than made)."""
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise UsageError(f"{path}: the folder for the {what} does not exist")
    if not os.access(folder, os.W_OK):
        raise UsageError(f"{path}: the folder for the {what} is not writable")


def folder_can_be_made(folder: str, flag: str, output: str | None = None) -> None:
    """`folder` is a folder, or can be made: its nearest existing ancestor is a writable folder
    (the render outputs and --plots create their folders). The error names `output`, the file
    that goes in `folder`, when there is one."""
    named = output or folder
    here = os.path.abspath(folder)
    if os.path.exists(here) and not os.path.isdir(here):
        raise UsageError(f"{named}: {flag} cannot write here: {folder} is a file, not a folder")
    while not os.path.exists(here):
        here = os.path.dirname(here)
    if not os.path.isdir(here):
        raise UsageError(f"{named}: {flag} cannot make its folder: {here} is a file, not a folder")
    if not os.access(here, os.W_OK):
        raise UsageError(f"{named}: {flag} cannot make its folder: {here} is not writable")


def check_pack_request(out: str, args) -> None:
    """pack's flags and outputs, before the scene is read."""
    check_pack_flags(args)
    check_pack_outputs(out, args)


def check_pack_outputs(out: str, args) -> None:
    """pack's (and demo's) output files: demo checks its flags before it makes its folder, and these after."""
    check_extension(out, "-o", STAGE_EXTENSIONS)
    output_folder_ok(out, "packed stage")
    if getattr(args, "render", None):
        folder_can_be_made(args.render, "--render")
    output_folder_ok(args.checkpoint or (out + ".checkpoint.npz"), "checkpoint")


def check_tolerance_flag(args) -> None:
    """--tolerance, where the command has it: a finite distance >= 0 in scene units."""
    tolerance = getattr(args, "tolerance", None)
    if tolerance is not None and not (math.isfinite(tolerance) and tolerance >= 0.0):
        raise UsageError(f"--tolerance must be a finite distance >= 0 in scene units, got {tolerance}")


def check_pack_flags(args) -> None:
    """pack's (and demo's) numbers and device, before any folder is made."""
    if getattr(args, "size", 1) < 1:
        raise UsageError(f"--size must be at least 1 pixel, got {args.size}")
    check_tolerance_flag(args)
    if args.seed is not None and args.seed < 0:
        raise UsageError(f"--seed must be >= 0, got {args.seed}")
    if args.max_iterations is not None and args.max_iterations < 1:
        raise UsageError(f"--max-iterations must be >= 1, got {args.max_iterations}")
    if args.checkpoint_every < 0:
        raise UsageError(f"--checkpoint-every must be >= 0, got {args.checkpoint_every}")
    check_device_flag(args.device, available=False)
    threads = getattr(args, "threads", None)
    if threads is not None and threads < 1:
        raise UsageError(f"--threads must be >= 1, got {threads}")


def check_device_flag(device: str | None, available: bool = True) -> None:
    """--device names a device (cpu, cuda, cuda:N) and, with `available`, one this machine has."""
    if device is None:
        return
    if not re.fullmatch(r"cpu|cuda(:[0-9]+)?", device):
        raise UsageError(f"--device must be cpu, cuda or cuda:N, got {device!r}")
    if available:
        check_device_available(device, "--device")


def check_device_available(device: str, named_by: str, hint: str = "") -> None:
    """A cuda device exists on this machine (asking Warp, quietly, only when one is asked for).
    `named_by` says where the device came from: "--device", or the scene's attribute; `hint`
    ends the error."""
    if not device.startswith("cuda"):
        return
    from apak.pipeline import cuda_device_count

    count = cuda_device_count()
    if count == 0:
        raise UsageError(f"{named_by} {device}: no CUDA device is available on this machine{hint}")
    index = int(device.partition(":")[2] or 0)
    if index >= count:
        raise UsageError(
            f"{named_by} {device}: this machine has {count} CUDA device(s), cuda:0 to cuda:{count - 1}{hint}"
        )


def check_render_request(args, outputs: dict) -> None:
    """render's flags and every output's extension and location, before the stage is read."""
    if not any(outputs.values()):
        raise UsageError(
            "render: name at least one output (--png, --exr, --svg, --svg-animated, --lottie, --gif, "
            "--mp4, --strip, --envelopes or --spacetime)"
        )
    if args.size < 1:
        raise UsageError(f"--size must be at least 1 pixel, got {args.size}")
    if args.frames is not None and args.frames < 1:
        raise UsageError(f"--frames must be at least 1, got {args.frames}")
    check_tolerance_flag(args)
    for kind, (flag, extensions) in RENDER_FILES.items():
        if outputs[kind]:
            check_extension(outputs[kind], flag, extensions)
            folder_can_be_made(os.path.dirname(os.path.abspath(outputs[kind])), flag, outputs[kind])
    for kind, flag in RENDER_FOLDERS.items():
        if outputs[kind]:
            folder_can_be_made(outputs[kind], flag)


def mjcf_frame(args) -> int | None:
    """check's --export-mjcf FRAME FILE: the frame index, with FILE's extension and folder checked
    (None without the flag)."""
    if not args.export_mjcf:
        return None
    text, target = args.export_mjcf
    if not re.fullmatch(r"[0-9]+", text):
        raise UsageError(f"--export-mjcf: FRAME must be a frame number (0, 1, ...), got {text!r}")
    check_extension(target, "--export-mjcf", (".xml",))
    output_folder_ok(target, "MJCF file")
    return int(text)


def check_check_request(args) -> None:
    """check's outputs, before the stage is read."""
    if args.json:
        check_extension(args.json, "--json", (".json",))
        output_folder_ok(args.json, "report")
    if args.plots:
        folder_can_be_made(args.plots, "--plots")
