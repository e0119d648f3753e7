"""``cuffguard users …`` (in-process, stdin replaced) and the demo account of ``cuffguard run``."""

from __future__ import annotations

import io
import json

import pytest

from cuffguard.cli import main
from cuffguard.commands.run import DEMO_EMAIL, ensure_demo
from cuffguard.store.db import Database
from cuffguard.store.patients import PatientRepository
from cuffguard.store.users import UserRepository

PW = "correct-horse-battery-staple"


def _users(db_path, *args: str, stdin: str = "", monkeypatch=None) -> int:
    monkeypatch.setattr("sys.stdin", io.StringIO(stdin))
    return main(["users", *args, "--db", str(db_path)])


def test_create_list_disable_enable_set_password(tmp_path, monkeypatch, capsys) -> None:
    db = tmp_path / "cg.db"
    assert _users(db, "create", "A@Clinic.test", "--role", "admin", "--name", "Ann", "--password-stdin",
                  stdin=PW + "\n", monkeypatch=monkeypatch) == 0
    assert "created admin a@clinic.test" in capsys.readouterr().out
    assert _users(db, "create", "b@clinic.test", "--role", "clinician", "--password-stdin", stdin=PW + "\r\n",
                  monkeypatch=monkeypatch) == 0
    capsys.readouterr()
    assert _users(db, "list", "--json", monkeypatch=monkeypatch) == 0
    listed = json.loads(capsys.readouterr().out)
    assert [(u["email"], u["role"], u["disabled"]) for u in listed] == [
        ("a@clinic.test", "admin", False), ("b@clinic.test", "clinician", False)]
    assert _users(db, "disable", "b@clinic.test", monkeypatch=monkeypatch) == 0
    assert _users(db, "list", monkeypatch=monkeypatch) == 0
    assert "disabled" in capsys.readouterr().out.splitlines()[-1]
    assert _users(db, "enable", "b@clinic.test", monkeypatch=monkeypatch) == 0
    assert _users(db, "set-password", "b@clinic.test", "--password-stdin", stdin="a-brand-new-password\n",
                  monkeypatch=monkeypatch) == 0
    repo = UserRepository(Database(db))
    assert repo.authenticate("b@clinic.test", PW) is None
    assert repo.authenticate("b@clinic.test", "a-brand-new-password") is not None  # the \r\n was not kept


@pytest.mark.parametrize("args, stdin, message", [
    (["create", "c@clinic.test", "--role", "clinician", "--password-stdin"], "short\n", "at least 12 characters"),
    (["create", "c@clinic.test", "--role", "clinician"], "", "--password-stdin"),
    (["create", "not-an-email", "--role", "clinician", "--password-stdin"], PW + "\n", "not an email"),
    (["disable", "nobody@clinic.test"], "", "no user with email nobody@clinic.test"),
    (["set-password", "nobody@clinic.test", "--password-stdin"], PW + "\n", "no user"),
])
def test_bad_input_is_one_clear_line_and_stores_nothing(tmp_path, monkeypatch, capsys, args, stdin, message) -> None:
    db = tmp_path / "cg.db"
    assert _users(db, *args, stdin=stdin, monkeypatch=monkeypatch) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert UserRepository(Database(db)).list() == []


def test_duplicate_and_no_password_on_the_command_line(tmp_path, monkeypatch, capsys) -> None:
    db = tmp_path / "cg.db"
    for expected in (0, 2):
        assert _users(db, "create", "a@clinic.test", "--role", "admin", "--password-stdin", stdin=PW + "\n",
                      monkeypatch=monkeypatch) == expected
    assert "already exists" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["users", "create", "x@clinic.test", "--role", "admin", "--password", PW, "--db", str(db)])


def test_demo_account_is_made_once_on_a_fresh_database(tmp_path) -> None:
    db = Database(tmp_path / "cg.db")
    email, password = ensure_demo(db)
    assert email == DEMO_EMAIL and password is not None and len(password) >= 12
    user = UserRepository(db).authenticate(DEMO_EMAIL, password)
    assert user is not None and user.role == "clinician"
    assert [p.code for p in PatientRepository(db).list_for(user.id)] == ["DEMO-001"]
    assert ensure_demo(db) == (DEMO_EMAIL, None), "later runs reuse it and never show the password again"
    assert password not in str(db.query("SELECT * FROM users")[0]["password_hash"])
    other = Database(tmp_path / "clinic.db")
    UserRepository(other).create("real@clinic.test", PW)
    assert ensure_demo(other) is None, "a clinic's database gets no demo account"
