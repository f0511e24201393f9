"""The command-line dispatcher."""

import subprocess
import sys

from tplfd import cli


def test_help_lists_every_command(capsys):
    assert cli.main(["--help"]) == 0
    out = capsys.readouterr().out
    for name in cli.COMMANDS:
        assert name in out


def test_unknown_command_is_a_usage_error(capsys):
    assert cli.main(["no-such-command"]) == 2
    assert "unknown command 'no-such-command'" in capsys.readouterr().err


# the commands whose --help (and option parsing) needs none of the heavy libraries (issue 13: a
# command starts in well under 0.3 s); plan's options need MotionConfig (numpy), launch, demo and
# record theirs need the recorder and the live view
LIGHT_COMMANDS = ("sim", "teach", "calibrate", "config", "reproduce", "evaluate", "bench", "router",
                  "view", "replay", "echo", "list", "hz", "stop")
HEAVY = ("numpy", "zenoh", "msgspec", "cv2", "scipy", "pinocchio", "torch", "mcap", "foxglove")


def test_a_commands_options_import_no_heavy_library():
    code = ("import argparse, importlib, sys\n"
            "from tplfd.cli import COMMANDS\n"
            f"for name in {LIGHT_COMMANDS!r}:\n"
            "    importlib.import_module(COMMANDS[name][0]).add_arguments(argparse.ArgumentParser())\n"
            f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
