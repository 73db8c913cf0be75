"""`npo keys create`: a self-signed key and certificate to try signed protocols with.

    npo keys create --out keys/ --name "Laboratory 12"
    NPO_SIGNING_PASSPHRASE='…' npo keys create --out keys/ --passphrase-env NPO_SIGNING_PASSPHRASE

A laboratory's real protocols are signed with the certificate its own authority issues for it; the
trial pair only lets the whole chain (issue, sign, verify) run before that certificate exists.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from app.cli.arguments import positive_int
from app.errors import NpoError


def register(commands: argparse._SubParsersAction) -> None:
    keys = commands.add_parser("keys", help="signing keys for the protocols")
    kinds = keys.add_subparsers(dest="keys_kind", metavar="create", required=True)
    create = kinds.add_parser("create", help="a self-signed key and certificate for trials")
    create.add_argument("--out", required=True, metavar="DIR", help="where signing-key.pem and the certificate go")
    create.add_argument(
        "--name",
        default="NPO Bench trial signature",
        help="the certificate's name, the laboratory's (default: NPO Bench trial signature)",
    )
    create.add_argument(
        "--days", type=positive_int, default=730, help="how many days the certificate is valid (default 730)"
    )
    create.add_argument(
        "--passphrase-env",
        metavar="VAR",
        help="encrypt the key with the passphrase held in this environment variable",
    )
    create.set_defaults(handler=_create)


def _create(args: argparse.Namespace) -> int:
    from app.reports.signing import CERT_ENV, KEY_ENV, PASSPHRASE_ENV
    from app.reports.trial_keys import create_trial_pair

    passphrase = None
    if args.passphrase_env:
        passphrase = os.environ.get(args.passphrase_env)
        if not passphrase:
            raise NpoError(f"--passphrase-env {args.passphrase_env}: that environment variable is not set")
    key, cert, identity = create_trial_pair(Path(args.out), args.name, args.days, passphrase)
    print(f"key:         {key} (owner only{', encrypted' if passphrase else ''})")
    print(f"certificate: {cert} «{identity.subject}», SHA-256 {identity.fingerprint}, valid {args.days} days")
    print("to sign protocols with it, in the station file:")
    print(f"  signing: {{key: {key.resolve()}, certificate: {cert.resolve()}", end="")
    print(f", passphrase_env: {args.passphrase_env}}}" if passphrase else "}")
    print(f"or in the environment: {KEY_ENV}={key.resolve()} {CERT_ENV}={cert.resolve()}", end="")
    print(f" {PASSPHRASE_ENV}=…" if passphrase else "")
    print("a self-signed certificate is for trials: the laboratory's protocols need the one its authority issues")
    return 0
