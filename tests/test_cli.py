"""The command line: every listed subcommand has working help; bad input gives one clear line."""

from __future__ import annotations

import pytest

from cuffguard.cli import build_parser, main


def _subcommands() -> list[str]:
    parser = build_parser()
    action = next(a for a in parser._actions if a.dest == "command")
    return sorted(action.choices)


def test_the_issue_commands_are_there() -> None:
    assert {"run", "server", "adapter", "analyze", "fit", "strength", "muscles", "simulate", "bench"} <= set(
        _subcommands())


@pytest.mark.parametrize("name", _subcommands())
def test_every_subcommand_has_help(name: str, capsys) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main([name, "--help"])
    assert exit_info.value.code == 0
    assert len(capsys.readouterr().out) > 100


def test_bad_input_is_one_clear_line(capsys) -> None:
    assert main(["muscles", "solve", "--pe", "nan", "--se", "45", "--ar", "0", "--json"]) == 2
    err = capsys.readouterr().err
    assert "error:" in err and "finite" in err and "Traceback" not in err


def test_no_command_prints_help(capsys) -> None:
    assert main([]) == 2
    assert "COMMAND" in capsys.readouterr().out


def test_build_grid_fills_the_cache_once_and_refuses_a_bad_step(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.setenv("CUFFGUARD_CACHE_DIR", str(tmp_path))
    assert main(["muscles", "build-grid", "--resolution-deg", "30"]) == 0
    files = list(tmp_path.glob("force-grid-*.npz"))
    assert len(files) == 1 and "ready in" in capsys.readouterr().out
    stamp = files[0].stat().st_mtime_ns
    assert main(["muscles", "build-grid", "--resolution-deg", "30"]) == 0  # found, not rebuilt
    assert files[0].stat().st_mtime_ns == stamp
    assert main(["muscles", "build-grid", "--resolution-deg", "0"]) == 2
    assert "resolution" in capsys.readouterr().err
    assert main(["muscles", "build-grid", "--resolution-deg", "30", "--robot-reach"]) == 0
    assert len(list(tmp_path.glob("robot-reach-*.npz"))) == 1 and "robot reach map" in capsys.readouterr().out
