"""Output paths are checked before the work: a clear error, never a late traceback."""

from __future__ import annotations

import pytest

from towerwind.cli._common import prepare_output
from towerwind.exceptions import ConfigurationError


def test_a_file_where_a_folder_is_needed_is_named(tmp_path):
    f = tmp_path / "afile"
    f.write_text("x")
    with pytest.raises(ConfigurationError, match=r"--out .*afile/x.nc: .*afile is a file"):
        prepare_output(f / "x.nc")
    with pytest.raises(ConfigurationError, match="--report .*afile: is a file, a folder"):
        prepare_output(f, directory=True, option="--report")
    with pytest.raises(ConfigurationError, match="is a folder, a file name is needed"):
        prepare_output(tmp_path)


def test_missing_folders_are_created(tmp_path):
    assert prepare_output(tmp_path / "a" / "b" / "x.nc") == tmp_path / "a" / "b" / "x.nc"
    assert (tmp_path / "a" / "b").is_dir()
    prepare_output(tmp_path / "c", directory=True)
    assert (tmp_path / "c").is_dir()


@pytest.mark.parametrize("command", ["identify", "estimate"])
def test_identify_and_estimate_check_out_before_reading_the_record(tmp_path, command):
    """The record does not even exist: the output path is refused first."""
    from typer.testing import CliRunner

    from towerwind.cli import app

    f = tmp_path / "afile"
    f.write_text("x")
    args = {"identify": ["identify", str(tmp_path / "nope.outb"), "--out", str(f / "m.json")],
            "estimate": ["estimate", str(tmp_path / "nope.outb"), "--turbine", "nrel-5mw",
                         "--out", str(f / "e.nc")]}[command]
    r = CliRunner().invoke(app, args)
    assert isinstance(r.exception, ConfigurationError), r.output
    assert "afile is a file, not a folder" in str(r.exception)
