"""The record of a run's input files (``cosim.input_record``): paths and SHA-256 digests,
and what has changed since."""

from __future__ import annotations

import hashlib
import json

from cosim.input_record import changed_inputs, file_digest, input_record


def test_the_digest_is_sha256_of_the_bytes(tmp_path):
    """Checked against hashlib over the whole file at once, for a file larger than the
    chunk the digest reads at a time (1 MiB)."""
    data = bytes(range(256)) * 5000  # 1.28 MB
    path = tmp_path / "big.bin"
    path.write_bytes(data)
    assert file_digest(path) == hashlib.sha256(data).hexdigest()


def test_changes_name_each_changed_or_missing_file(tmp_path, monkeypatch):
    """Paths are stored absolute (a relative one taken from the working folder), so
    the record is read the same from anywhere; a rewrite with the same bytes is no change,
    other bytes and a removed file are, each named by its key."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "a.AT2").write_text("one")
    (tmp_path / "b.toml").write_text("two")
    stored = input_record({"earthquake.files[0]": "a.AT2", "train.vehicle": "b.toml"})
    entries = json.loads(stored)
    assert entries["earthquake.files[0]"]["path"] == str(tmp_path / "a.AT2")
    assert entries["train.vehicle"]["sha256"] == hashlib.sha256(b"two").hexdigest()
    monkeypatch.chdir("/")
    assert changed_inputs(stored) == []
    (tmp_path / "a.AT2").write_text("one")
    assert changed_inputs(stored) == []
    (tmp_path / "a.AT2").write_text("One")
    (tmp_path / "b.toml").unlink()
    changes = changed_inputs(stored)
    assert len(changes) == 2
    assert changes[0].startswith("earthquake.files[0]: ") and "has changed" in changes[0]
    assert changes[1].startswith("train.vehicle: ") and "cannot be read" in changes[1]


def test_no_record_or_a_broken_one_counts_as_a_change():
    """A run file written before runs recorded their inputs, or with text that is not a
    record, cannot show that it read the same inputs."""
    assert len(changed_inputs(None)) == 1
    assert "not a record" in changed_inputs("{not json")[0]
    assert "not a record" in changed_inputs(json.dumps({"x": {"path": "p"}}))[0]
    assert changed_inputs(json.dumps({})) == []


def test_a_run_that_would_read_other_files_now_is_a_change(tmp_path):
    """With the inputs a run would read now: another path for a key, a key no longer read
    and one read in addition are each a change; the same paths (given relative or not) are
    none."""
    a, b = tmp_path / "a.AT2", tmp_path / "b.AT2"
    a.write_text("one")
    b.write_text("one")
    stored = input_record({"earthquake.files[0]": a})
    assert changed_inputs(stored, {"earthquake.files[0]": a}) == []
    moved = changed_inputs(stored, {"earthquake.files[0]": b})
    assert moved == [f"earthquake.files[0]: a run now reads {b}, this one read {a}"]
    assert "a run now reads no file" in changed_inputs(stored, {})[0]
    added = changed_inputs(stored, {"earthquake.files[0]": a, "train.vehicle": b})
    assert added == [f"train.vehicle: a run now reads {b}, this one read no file"]


def test_a_link_is_recorded_as_the_link(tmp_path):
    """A record reached through a symbolic link is recorded under the link's path, so that
    pointing the link at another file is a change."""
    one, two = tmp_path / "one.AT2", tmp_path / "two.AT2"
    one.write_text("one")
    two.write_text("two")
    link = tmp_path / "record.AT2"
    link.symlink_to(one)
    stored = input_record({"earthquake.files[0]": link})
    assert json.loads(stored)["earthquake.files[0]"]["path"] == str(link)
    assert changed_inputs(stored, {"earthquake.files[0]": link}) == []
    link.unlink()
    link.symlink_to(two)
    assert "has changed" in changed_inputs(stored, {"earthquake.files[0]": link})[0]
