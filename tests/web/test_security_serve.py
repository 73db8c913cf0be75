"""Issue 14's console items that need more than one request: a protocol issued only by a POST, signed
with the station's key and recorded with who issued it, a GET of one not issued a preview; `npo serve`
over TLS and its warning without; DNS rebinding and framing tried in Chromium."""

from __future__ import annotations

import datetime as dt
import ipaddress
import os
import sqlite3
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import httpx
import pytest
from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import NameOID
from support.engine_support import NO_INSTRUMENTS
from support.sim_campaign import Campaign, copy_db
from web.conftest import CHROMIUM, CHROMIUM_ARGS
from web.live import serving
from web.serving import Server, start_server
from web.test_security import PASSWORD, client, signed_in, token

from app.cli.main import main
from app.reports.signing import load_signer
from app.reports.trial_keys import create_trial_pair
from app.storage.store import Store
from app.web.accounts import Accounts


def record(db: Path) -> dict[str, list[tuple[Any, ...]]]:
    with sqlite3.connect(db) as conn:
        return {
            table: conn.execute(f"SELECT * FROM {table}").fetchall()
            for table in ("protocols", "protocol_revisions", "protocol_copies")
        } | {"issued_by": conn.execute("SELECT issued_by FROM protocol_issues").fetchall()}


@pytest.fixture
def lab(sim_campaign: Campaign, tmp_path: Path) -> tuple[Path, Path, Path, Campaign]:
    db = copy_db(sim_campaign.db, tmp_path / "npo.sqlite")
    key, cert, _ = create_trial_pair(tmp_path / "keys", "Лаборатория 12")
    return db, key, cert, sim_campaign


def test_a_protocol_is_issued_by_a_post_signed_and_a_get_only_looks(
    lab: tuple[Path, Path, Path, Campaign], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    db, key, cert, campaign = lab
    run_id = campaign.ids["stage2"]
    with Store(db) as store:
        operator = store.show_run(run_id)["operator"]
    with serving(db, signer=load_signer(key, cert)) as live:
        browser = client(live)
        page = browser.get(f"/runs/{run_id}").text
        assert 'id="protocol-issue"' in page and 'id="protocol-pdf"' not in page
        before = record(db)
        preview = browser.get(f"/runs/{run_id}/protocol.html")
        assert preview.status_code == 200 and "PREVIEW — the protocol is not issued" in preview.text
        assert "NPO-20" not in preview.text and "НПО-20" not in preview.text, "a preview has no number"
        assert browser.get(f"/runs/{run_id}/protocol.pdf").status_code == 409, "no PDF of a protocol not issued"
        assert record(db) == before, "looking issued nothing"

        issued = browser.post(f"/runs/{run_id}/protocol/issue", data={"csrf_token": token(page)})
        assert issued.status_code == 303
        after = record(db)
        assert len(after["protocols"]) == len(before["protocols"]) + 1
        assert after["issued_by"][-2:] == [(operator,), (operator,)], "on the loopback the run's operator issues"
        page = browser.get(f"/runs/{run_id}").text
        assert 'id="protocol-designation"' in page and 'id="protocol-pdf"' in page
        pdf = browser.get(f"/runs/{run_id}/protocol.pdf")
        html = browser.get(f"/runs/{run_id}/protocol.html")
        signature = browser.get(f"/runs/{run_id}/protocol.html.p7s")
        assert pdf.headers["content-type"] == "application/pdf" and "PREVIEW" not in html.text
        assert record(db) == after, "serving the files of record records nothing"
    for name, answer in (("p.pdf", pdf), ("p.html", html)):
        (tmp_path / name).write_bytes(answer.content)
    (tmp_path / "p.html.p7s").write_bytes(signature.content)
    for name in ("p.pdf", "p.html"):
        capsys.readouterr()
        command = ["report", "--verify", str(tmp_path / name), "--db", str(db), "--certificate", str(cert)]
        # in a thread of its own, as at a terminal: pyHanko's validation runs an event loop of its own,
        # which it cannot in this thread while the suite's Playwright keeps one running here
        with ThreadPoolExecutor(1) as thread:
            status = thread.submit(main, command).result()
        assert status == 0, capsys.readouterr().err


def test_a_protocol_issued_by_a_signed_in_user_is_recorded_as_theirs(lab: tuple[Path, Path, Path, Campaign]) -> None:
    db, _, _, campaign = lab
    run_id = campaign.ids["stage3"]
    with Accounts(db) as accounts:
        accounts.add_user("petrov", PASSWORD)
    with serving(db, "0.0.0.0") as live:
        browser = signed_in(live, "petrov")
        page = browser.get(f"/runs/{run_id}").text
        assert browser.post(f"/runs/{run_id}/protocol/issue", data={"csrf_token": token(page)}).status_code == 303
        assert "PREVIEW" not in browser.get(f"/runs/{run_id}/protocol.html").text
    assert record(db)["issued_by"] == [("petrov",), ("petrov",)]


# ---------------------------------------------------------------------------------- TLS
def self_signed(folder: Path) -> tuple[Path, Path]:
    key = ec.generate_private_key(ec.SECP256R1())
    name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, "bench.lab.local")])
    now = dt.datetime.now(dt.UTC)
    cert = (
        x509.CertificateBuilder()
        .subject_name(name)
        .issuer_name(name)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - dt.timedelta(minutes=5))
        .not_valid_after(now + dt.timedelta(days=1))
        .add_extension(
            x509.SubjectAlternativeName(
                [x509.DNSName("bench.lab.local"), x509.IPAddress(ipaddress.ip_address("127.0.0.1"))]
            ),
            critical=False,
        )
        .add_extension(x509.BasicConstraints(ca=True, path_length=None), critical=True)
        .sign(key, hashes.SHA256())
    )
    cert_path, key_path = folder / "bench.crt", folder / "bench.key"
    cert_path.write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    key_path.write_bytes(
        key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption())
    )
    os.chmod(key_path, 0o600)
    return cert_path, key_path


def printed(server: Server, text: str, timeout_s: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if text in "".join(server.output):
            return True
        time.sleep(0.05)
    return False


def test_npo_serve_over_tls_sends_hsts_and_a_secure_cookie_and_warns_without(tmp_path: Path) -> None:
    station = tmp_path / "station.yaml"
    station.write_text(NO_INSTRUMENTS, encoding="utf-8")
    cert, key = self_signed(tmp_path)
    common = ("--station", str(station), "--host", "0.0.0.0", "--lang", "en")
    secure = start_server(tmp_path / "tls.sqlite", *common, "--certfile", str(cert), "--keyfile", str(key))
    try:
        assert secure.url.startswith("https://")
        port = secure.url.rsplit(":", 1)[1]
        with httpx.Client(base_url=f"https://127.0.0.1:{port}", verify=str(cert), follow_redirects=False) as tls:
            answer = tls.get("/login")
            assert answer.status_code == 200
            assert answer.headers["strict-transport-security"].startswith("max-age=")
            assert "; Secure" in answer.headers["set-cookie"] and "HttpOnly" in answer.headers["set-cookie"]
        with pytest.raises(httpx.HTTPError):
            httpx.get(f"http://127.0.0.1:{port}/login", timeout=5)
        assert printed(secure, "answers only to the names")
        assert "in clear" not in "".join(secure.output)
    finally:
        assert secure.stop() == 0, "".join(secure.output)
    plain = start_server(tmp_path / "plain.sqlite", *common)
    try:
        assert printed(plain, "WARNING: the console listens on the network without TLS")
        answer = httpx.get(f"http://127.0.0.1:{plain.url.rsplit(':', 1)[1]}/login")
        assert "strict-transport-security" not in answer.headers and "Secure" not in answer.headers["set-cookie"]
    finally:
        assert plain.stop() == 0, "".join(plain.output)


def test_npo_serve_refuses_a_certificate_it_cannot_use(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cert, _ = self_signed(tmp_path)
    other_key = tmp_path / "other.key"
    other_key.write_bytes(
        ec.generate_private_key(ec.SECP256R1()).private_bytes(
            serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()
        )
    )
    station = tmp_path / "station.yaml"
    station.write_text(NO_INSTRUMENTS, encoding="utf-8")
    base = ["serve", "--station", str(station), "--db", str(tmp_path / "npo.sqlite"), "--port", "0"]
    assert main([*base, "--certfile", str(cert)]) != 0
    assert "both --certfile and --keyfile" in capsys.readouterr().err
    assert main([*base, "--certfile", str(cert), "--keyfile", str(other_key)]) != 0
    assert "cannot serve TLS" in capsys.readouterr().err


# ---------------------------------------------------------------------------------- in Chromium
def test_dns_rebinding_and_framing_are_refused_in_chromium(tmp_path: Path, browser: Any) -> None:
    with serving(tmp_path / "npo.sqlite") as live:
        # a Chromium of its own, where the attacker's name resolves to this machine, as after a rebinding
        rule = "--host-resolver-rules=MAP rebound.example 127.0.0.1"
        rebinding = browser.browser_type.launch(executable_path=str(CHROMIUM), args=[*CHROMIUM_ARGS, rule])
        try:
            page = rebinding.new_page()
            messages: list[str] = []
            page.on("console", lambda message: messages.append(message.text))
            rebound = page.goto(f"http://rebound.example:{live.port}/start")
            assert rebound is not None and rebound.status == 400 and "allowed-host" in page.content()
            posted = page.evaluate(
                "() => fetch('/start', {method: 'POST', body: new URLSearchParams({procedure: 'console_test',"
                " device: 'X', operator: 'Y'})}).then(r => r.status)"
            )
            assert posted == 400
            own = page.goto(f"{live.url}/start")
            assert own is not None and own.status == 200
            page.wait_for_load_state("networkidle")
            assert not [m for m in messages if "Content Security Policy" in m], messages
            other = rebinding.new_page()  # another site's page, under no policy of the console's
            other.on("console", lambda message: messages.append(message.text))
            other.set_content(f'<iframe id="console" src="{live.url}/start"></iframe>')
            other.wait_for_timeout(500)
            framed = other.frame_locator("#console").locator("#start-form")
            assert framed.count() == 0, "the console is never shown in a frame"
            assert any("frame-ancestors" in m for m in messages), messages
        finally:
            rebinding.close()
    with sqlite3.connect(tmp_path / "npo.sqlite") as conn:
        assert conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 0
