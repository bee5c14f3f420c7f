"""Endpoint delays as a setting: a tuned view of a Vosk model, the installed one untouched."""

from __future__ import annotations

import pytest

from poseapp import defaults
from poseapp.speech.asr import (
    EndpointDelays,
    model_conf_with,
    remove_orphaned_views,
    tuned_model_dir,
)

KO_CONF = """--min-active=200
--beam=10.0
--endpoint.silence-phones=1:2:3:4:5:6:7:8:9:10
--endpoint.rule2.min-trailing-silence=0.5
--endpoint.rule3.min-trailing-silence=1.0
--endpoint.rule4.min-trailing-silence=2.0
"""


def test_defaults_and_parsing():
    assert (EndpointDelays().rule2, EndpointDelays().rule3, EndpointDelays().rule4) == \
        defaults.ENDPOINT_DELAYS
    assert EndpointDelays.parse("0.1,0.6,1.1") == EndpointDelays(0.1, 0.6, 1.1)
    assert EndpointDelays.parse("0.3/0.8/1.5") == EndpointDelays(0.3, 0.8, 1.5)
    for bad in ("0.2,0.7", "a,b,c", "0.7,0.2,1.2", "0,0.5,1", "0.2,0.7,99"):
        with pytest.raises(ValueError) as error:
            EndpointDelays.parse(bad)
        assert "\n" not in str(error.value)


def test_join_window_follows_the_last_endpoint_delay():
    assert defaults.ENDPOINT_DELAYS[2] < defaults.JOIN_WINDOW_SECONDS


def test_conf_rules_are_replaced_and_the_rest_kept():
    text = model_conf_with(KO_CONF, EndpointDelays(0.2, 0.7, 1.2))
    lines = text.splitlines()
    assert "--endpoint.rule2.min-trailing-silence=0.2" in lines
    assert "--endpoint.rule3.min-trailing-silence=0.7" in lines
    assert "--endpoint.rule4.min-trailing-silence=1.2" in lines
    assert sum("rule2" in line for line in lines) == 1
    assert "--beam=10.0" in lines and "--endpoint.silence-phones=1:2:3:4:5:6:7:8:9:10" in lines
    added = model_conf_with("--beam=13\n", EndpointDelays(0.2, 0.7, 1.2))  # rules absent: added
    assert added.count("min-trailing-silence") == 3


def fake_model(root):
    (root / "am").mkdir(parents=True)
    (root / "am" / "final.mdl").write_bytes(b"model")
    (root / "graph").mkdir()
    (root / "graph" / "HCLr.fst").write_bytes(b"fst")
    (root / "conf").mkdir()
    (root / "conf" / "model.conf").write_text(KO_CONF)
    (root / "conf" / "mfcc.conf").write_text("--use-energy=false\n")
    return root


def test_tuned_view_links_everything_but_the_conf(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    model = fake_model(tmp_path / "vosk-model-x")
    view = tuned_model_dir(model, EndpointDelays(0.2, 0.7, 1.2))
    assert view.parent == tmp_path / "cache" / "poseapp" / "vosk"
    assert (view / "am").is_symlink() and (view / "am" / "final.mdl").read_bytes() == b"model"
    assert (view / "conf" / "mfcc.conf").is_symlink()
    assert not (view / "conf" / "model.conf").is_symlink()
    assert "rule2.min-trailing-silence=0.2" in (view / "conf" / "model.conf").read_text()
    assert (model / "conf" / "model.conf").read_text() == KO_CONF  # the original untouched
    assert tuned_model_dir(model, EndpointDelays(0.2, 0.7, 1.2)) == view  # made once
    assert tuned_model_dir(model, EndpointDelays(0.1, 0.6, 1.1)) != view


def test_views_of_a_model_that_is_gone_are_removed_when_a_view_is_made(tmp_path, monkeypatch):
    import shutil

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    gone = tuned_model_dir(fake_model(tmp_path / "temporary"), EndpointDelays())
    kept = tuned_model_dir(fake_model(tmp_path / "installed"), EndpointDelays())
    shutil.rmtree(tmp_path / "temporary")
    assert gone.is_dir()  # nothing is removed until a view is made
    staging = gone.parent / ".tuning-inprogress"
    staging.mkdir()
    made = tuned_model_dir(tmp_path / "installed", EndpointDelays(0.1, 0.6, 1.1))
    assert not gone.exists() and kept.is_dir() and made.is_dir() and staging.is_dir()
    assert remove_orphaned_views(gone.parent) == []


def test_unwritable_cache_falls_back_to_a_temporary_folder(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))
    monkeypatch.setenv("TMPDIR", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)
    view = tuned_model_dir(fake_model(tmp_path / "m"), EndpointDelays())
    assert str(view).startswith(str(tmp_path / "tmp"))
