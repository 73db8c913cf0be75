"""Protocols a forger cannot pass off as issued (issue 14): each number, language and format issued
once, an amendment only as a numbered revision, PAdES-signed PDFs and detached-signed HTML, a record of
issue that SQLite keeps append-only, and `npo report --verify` saying which of its two checks failed."""

from __future__ import annotations

import asyncio
import dataclasses
import datetime as dt
import io
import shutil
import sqlite3
import stat
from pathlib import Path

import pytest
from asn1crypto import cms
from pypdf import PdfReader
from support.sim_campaign import Campaign, copy_db

from app.cli.main import main
from app.reports import issue_protocols, registry
from app.reports.protocol import build
from app.reports.render import render_html, render_pdf
from app.reports.signing import (
    CERT_ENV,
    KEY_ENV,
    SigningError,
    configured_signer,
    identity_of,
    load_signer,
    read_certificate,
)
from app.reports.trial_keys import create_trial_pair
from app.storage.store import Store

ISSUED = dt.date(2026, 12, 14)
AMENDED = dt.date(2027, 1, 5)


@dataclasses.dataclass
class Lab:
    folder: Path
    db: Path
    key: Path
    cert: Path
    stage2: int
    files: dict[str, Path]
    """format → the signed file of record, English."""


@pytest.fixture(scope="module")
def lab(tmp_path_factory: pytest.TempPathFactory, sim_campaign: Campaign) -> Lab:
    folder = tmp_path_factory.mktemp("signed")
    key, cert, _ = create_trial_pair(folder / "keys", "Лаборатория 12")
    db = copy_db(sim_campaign.db, folder / "npo.sqlite")
    ids = sim_campaign.ids
    with Store(db) as store:
        issued = issue_protocols(
            store,
            [ids["stage2"]],
            folder / "issued",
            ("en",),
            today=ISSUED,
            signer=load_signer(key, cert),
            issued_by="Ivanov I.",
        )
    return Lab(folder, db, key, cert, ids["stage2"], {item.format: item.path for item in issued})


def verify(lab: Lab, path: Path, capsys: pytest.CaptureFixture[str], *extra: str) -> tuple[int, str]:
    status = main(["report", "--verify", str(path), "--db", str(lab.db), *extra])
    captured = capsys.readouterr()
    return status, captured.out + captured.err


def test_the_signed_pdf_verifies_with_pyhanko_against_the_certificate(lab: Lab) -> None:
    from pyhanko.keys import load_cert_from_pemder
    from pyhanko.pdf_utils.reader import PdfFileReader
    from pyhanko.sign.validation import SignatureCoverageLevel, async_validate_detached_cms, validate_pdf_signature
    from pyhanko.sign.validation.settings import KeyUsageConstraints
    from pyhanko_certvalidator import ValidationContext

    trusted = load_cert_from_pemder(str(lab.cert))
    usage = KeyUsageConstraints(key_usage={"non_repudiation"})
    (signature,) = PdfFileReader(io.BytesIO(lab.files["pdf"].read_bytes())).embedded_signatures
    status = validate_pdf_signature(signature, ValidationContext(trust_roots=[trusted]), key_usage_settings=usage)
    assert status.bottom_line and status.intact and status.valid and status.trusted
    assert status.coverage == SignatureCoverageLevel.ENTIRE_FILE
    assert signature.sig_object["/SubFilter"] == "/ETSI.CAdES.detached", "PAdES, not adbe.pkcs7.detached"
    html = lab.files["html"].read_bytes()
    p7s = cms.ContentInfo.load(Path(f"{lab.files['html']}.p7s").read_bytes())["content"]
    detached = asyncio.run(
        async_validate_detached_cms(
            html, p7s, signer_validation_context=ValidationContext(trust_roots=[trusted]), key_usage_settings=usage
        )
    )
    assert detached.bottom_line
    assert not asyncio.run(
        async_validate_detached_cms(
            html + b" ",
            p7s,
            signer_validation_context=ValidationContext(trust_roots=[trusted]),
            key_usage_settings=usage,
        )
    ).intact


def test_the_signed_pdf_begins_with_its_unsigned_rendering_of_record(lab: Lab) -> None:
    data = lab.files["pdf"].read_bytes()
    with Store(lab.db) as store:
        match = registry.find_file(store, registry.sha256_bytes(data))
        assert match is not None
        unsigned = render_pdf(lab.files["html"].read_bytes(), match.revision.issued, f"{match.protocol.number}/rev0/en")
    assert registry.sha256_bytes(unsigned) == match.file.unsigned_sha256, "the unsigned rendering is reproducible"
    assert data.startswith(unsigned), "the signature is an incremental update after the content"


def test_the_protocol_names_its_signature(lab: Lab) -> None:
    text = lab.files["html"].read_text(encoding="utf-8")
    assert "Signed electronically: the PDF with a PAdES signature" in text
    assert "«Лаборатория 12»" in text
    assert identity_of(read_certificate(lab.cert)).fingerprint in text
    assert "Not signed electronically" not in text


def test_an_untouched_protocol_passes_both_checks(lab: Lab, capsys: pytest.CaptureFixture[str]) -> None:
    for fmt, kind in (("pdf", "PAdES, valid"), ("html", "detached CMS, valid")):
        status, out = verify(lab, lab.files[fmt], capsys, "--certificate", str(lab.cert))
        assert status == 0, out
        assert f"matches protocol NPO-2026-0001 (en, {fmt})" in out
        assert "record:    OK — the file of record" in out and "issued 2026-12-14 by Ivanov I." in out
        assert f"signature: OK — {kind}, by «Лаборатория 12»" in out
        assert f"trusted certificate: {lab.cert}" in out


def test_a_pdf_edited_by_one_byte_fails_both_checks(
    lab: Lab, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = bytearray(lab.files["pdf"].read_bytes())
    content = data.index(b"stream", 2000) + 40  # inside a page's content, which the signature covers
    data[content] ^= 0x01
    edited = tmp_path / lab.files["pdf"].name
    edited.write_bytes(bytes(data))
    status, out = verify(lab, edited, capsys, "--certificate", str(lab.cert))
    assert status == 1
    assert "DOES NOT MATCH protocol NPO-2026-0001 (en, pdf)" in out
    assert "record:    FAILED — its SHA-256" in out and "is not that of the file of record" in out
    assert "signature: FAILED — the signed content was altered" in out


def test_bytes_appended_after_the_signature_fail(lab: Lab, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    appended = tmp_path / lab.files["pdf"].name
    appended.write_bytes(lab.files["pdf"].read_bytes() + b"\n% added\n")
    status, out = verify(lab, appended, capsys)
    assert status == 1
    assert "signature: FAILED — bytes were added to the file after its signature" in out


def test_an_html_edited_by_one_byte_fails(lab: Lab, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    html = lab.files["html"]
    edited = tmp_path / html.name
    edited.write_bytes(html.read_bytes().replace(b"<h1>", b"<h1 >", 1))
    shutil.copy(f"{html}.p7s", f"{edited}.p7s")
    status, out = verify(lab, edited, capsys, "--certificate", str(lab.cert))
    assert status == 1
    assert "record:    FAILED" in out and "signature: FAILED — the signed content was altered" in out
    Path(f"{edited}.p7s").unlink()
    status, out = verify(lab, edited, capsys)
    assert status == 1 and f"the HTML has no detached signature beside it ({edited.name}.p7s)" in out
    alone = tmp_path / "alone" / html.name
    alone.parent.mkdir()
    shutil.copy(html, alone)
    status, out = verify(lab, alone, capsys, "--certificate", str(lab.cert))
    assert status == 0, out
    assert "the signature of record: no" in out, "the record's signature stands in for a .p7s left behind"


def test_a_protocol_rendered_from_an_edited_database_fails_and_is_amended_only_as_a_revision(
    tmp_path: Path, sim_campaign: Campaign, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    key, cert, _ = create_trial_pair(tmp_path / "keys", "Лаборатория 12")
    forger_key, forger_cert, _ = create_trial_pair(tmp_path / "forger", "Лаборатория 12")
    db = copy_db(sim_campaign.db, tmp_path / "npo.sqlite")
    ids = sim_campaign.ids
    with Store(db) as store:
        (original,) = issue_protocols(
            store, [ids["stage2"]], tmp_path / "issued", ("en",), ("pdf",), ISSUED, signer=load_signer(key, cert)
        )
    with sqlite3.connect(db) as raw:  # the forger's edit, beside the application
        changed = raw.execute(
            "UPDATE measurements SET value = value + 0.01 WHERE name = 'eps_n' AND step_id IN "
            "(SELECT id FROM steps WHERE run_id = ?)",
            (ids["stage2"],),
        ).rowcount
    assert changed >= 1
    with Store(db) as store:
        record = registry.find(store, [ids["stage2"]])
        assert record is not None
        edition = record.edition(0, record.issued, None, None, None)
        forged_html = render_html(dataclasses.replace(build(store, record), record=edition), "en")
        forged_pdf = render_pdf(forged_html, record.issued, f"{record.number}/rev0/en")
    forgery = tmp_path / "forged" / original.path.name
    forgery.parent.mkdir()
    forgery.write_bytes(forged_pdf)
    base = ["report", "--db", str(db), "--certificate", str(cert), "--verify"]
    assert main([*base, str(forgery)]) == 1
    out = capsys.readouterr().err
    assert "DOES NOT MATCH protocol NPO-2026-0001 (en, pdf)" in out
    assert "record:    FAILED" in out and "signature: FAILED — the PDF carries no signature" in out
    forgery.write_bytes(load_signer(forger_key, forger_cert).sign_pdf(forged_pdf, "issued", "Лаборатория 12"))
    assert main([*base, str(forgery)]) == 1
    assert "signature: FAILED — the signer's certificate is not the trusted one" in capsys.readouterr().err
    assert main([*base, str(original.path)]) == 0, "the file of record still holds"
    capsys.readouterr()

    monkeypatch.setenv(KEY_ENV, str(key))
    monkeypatch.setenv(CERT_ENV, str(cert))
    again = ["report", str(ids["stage2"]), "--lang", "en", "--db", str(db), "--out", str(tmp_path / "again")]
    assert main([*again, "--by", "Petrov P."]) == 0
    out = capsys.readouterr().out
    assert "NPO-2026-0001-rev1.en.pdf: NPO-2026-0001 rev. 1 (en, pdf) issued" in out
    assert "by Petrov P., an amendment replacing NPO-2026-0001 (the content changed)" in out
    amended = tmp_path / "again" / "NPO-2026-0001-rev1.en.pdf"
    text = " ".join(page.extract_text() for page in PdfReader(amended).pages)
    assert "NPO-2026-0001 rev. 1" in text
    assert "Amended report: revision 1 of" in text and "replacing NPO-2026-0001 of 2026-12-14" in text
    assert main([*base, str(amended)]) == 0
    assert "matches protocol NPO-2026-0001 rev. 1 (en, pdf)" in capsys.readouterr().out
    assert main([*base, str(original.path)]) == 0, "an amendment does not unmake what was issued"
    with Store(db) as store:
        rows = store.conn.execute(
            "SELECT revision, issued_by, signer IS NOT NULL AS signed FROM protocol_revisions ORDER BY revision"
        ).fetchall()
    assert [tuple(row) for row in rows] == [(0, rows[0]["issued_by"], 1), (1, "Petrov P.", 1)]


def test_rendering_again_gives_the_file_of_record_and_logs_the_copy(lab: Lab, tmp_path: Path) -> None:
    with Store(lab.db) as store:
        count = store.conn.execute("SELECT COUNT(*) FROM protocol_revisions").fetchone()[0]
        again = issue_protocols(
            store, [lab.stage2], tmp_path, ("en",), today=AMENDED, signer=None, issued_by="Sidorov S."
        )
        assert store.conn.execute("SELECT COUNT(*) FROM protocol_revisions").fetchone()[0] == count
        copies = store.conn.execute("SELECT issued_by FROM protocol_copies").fetchall()
    for item in again:
        assert not item.new and item.designation == "NPO-2026-0001" and item.issued == "2026-12-14"
        assert item.path.read_bytes() == lab.files[item.format].read_bytes(), "the signed file of record, not re-signed"
        assert item.signer == "Лаборатория 12", "signed at its issue, though no key is configured now"
    assert Path(f"{again[0].path}.p7s").read_bytes() == Path(f"{lab.files['html']}.p7s").read_bytes()
    assert [row[0] for row in copies][-2:] == ["Sidorov S.", "Sidorov S."]


def test_the_record_of_issue_is_append_only(lab: Lab) -> None:
    with sqlite3.connect(lab.db) as raw:
        for statement in (
            "UPDATE protocol_issues SET sha256 = 'forged'",
            "DELETE FROM protocol_issues",
            "UPDATE protocol_revisions SET content_sha256 = 'forged'",
            "DELETE FROM protocol_revisions",
            "UPDATE protocols SET issued = '2020-01-01'",
            "DELETE FROM protocols",
            "UPDATE protocol_copies SET issued_by = 'nobody'",
            "DELETE FROM protocol_copies",
            "INSERT INTO protocol_files (protocol_id, lang, format, sha256, size_bytes, file_name, written) "
            "SELECT id, 'en', 'pdf', 'forged', 1, 'x.pdf', '2026-01-01' FROM protocols",
        ):
            with pytest.raises(sqlite3.IntegrityError, match="append-only|closed"):
                raw.execute(statement)
    with Store(lab.db) as store:
        assert store.conn.execute("SELECT COUNT(*) FROM protocol_issues").fetchone()[0] >= 2


def test_without_a_key_the_protocol_is_issued_unsigned_and_says_so(
    tmp_path: Path, sim_campaign: Campaign, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    for name in (KEY_ENV, CERT_ENV):
        monkeypatch.delenv(name, raising=False)
    db = copy_db(sim_campaign.db, tmp_path / "npo.sqlite")
    ids = sim_campaign.ids
    assert (
        main(["report", str(ids["stage2"]), "--lang", "ru", "--db", str(db), "--out", str(tmp_path), "--by", "Иванов"])
        == 0
    )
    out = capsys.readouterr().out
    assert out.count("НЕ ПОДПИСАН: при выпуске ключ подписи не был задан") == 2, "said in the protocols' language"
    html = tmp_path / "NPO-2026-0001.ru.html"
    assert "Не подписан электронной подписью" in html.read_text(encoding="utf-8")
    assert not Path(f"{html}.p7s").exists()
    assert main(["report", "--verify", str(tmp_path / "NPO-2026-0001.ru.pdf"), "--db", str(db)]) == 0
    out = capsys.readouterr().out
    assert "record:    OK" in out and "issued" in out and "by Иванов" in out
    assert "signature: NONE — issued unsigned: only the record of issue vouches for this file" in out


def test_a_station_file_names_the_key_and_an_encrypted_one_needs_its_passphrase(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], sim_campaign: Campaign
) -> None:
    monkeypatch.setenv("LAB_KEY_PASS", "a long pass phrase")
    assert (
        main(
            ["keys", "create", "--out", str(tmp_path / "keys"), "--name", "Lab 12", "--passphrase-env", "LAB_KEY_PASS"]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "passphrase_env: LAB_KEY_PASS" in out
    key = tmp_path / "keys" / "signing-key.pem"
    assert stat.S_IMODE(key.stat().st_mode) == 0o600
    assert b"ENCRYPTED" in key.read_bytes()
    station = tmp_path / "station.yaml"
    station.write_text(
        "site: {name: Lab, latitude_deg: 55.75}\ninstruments: {}\n"
        "signing: {key: keys/signing-key.pem, certificate: keys/signing-certificate.pem, passphrase_env: LAB_KEY_PASS}\n",
        encoding="utf-8",
    )
    db = copy_db(sim_campaign.db, tmp_path / "npo.sqlite")
    ids = sim_campaign.ids
    args = ["report", str(ids["stage1"]), "--lang", "en", "--format", "pdf", "--db", str(db), "--out", str(tmp_path)]
    assert main([*args, "--station", str(station)]) == 0
    assert "signed by «Lab 12» (PAdES)" in capsys.readouterr().out
    assert (
        main(["report", "--verify", str(tmp_path / "NPO-2026-0001.en.pdf"), "--db", str(db), "--station", str(station)])
        == 0
    )
    assert "trusted certificate: " in capsys.readouterr().out
    monkeypatch.delenv("LAB_KEY_PASS")
    assert main([*args, "--station", str(station)]) == 2
    err = capsys.readouterr().err
    assert f"{station}:3:10: " in err, "the signing section that named the key"
    assert "the key is encrypted and no passphrase was given (set LAB_KEY_PASS)" in err
    assert main(["keys", "create", "--out", str(tmp_path / "keys")]) == 2
    assert "exists already: a key is never overwritten" in capsys.readouterr().err


def test_a_key_that_is_not_the_certificates_is_refused(tmp_path: Path) -> None:
    key, _, _ = create_trial_pair(tmp_path / "a", "A")
    _, cert, _ = create_trial_pair(tmp_path / "b", "B")
    with pytest.raises(SigningError, match="signing-key.pem: the signing key is not the key of the certificate of B"):
        load_signer(key, cert)
    with pytest.raises(SigningError, match="not an X.509 certificate"):
        load_signer(key, key)
    with pytest.raises(SigningError, match="NPO_SIGNING_KEY is set but NPO_SIGNING_CERT is not"):
        configured_signer(environ={KEY_ENV: str(key)})
