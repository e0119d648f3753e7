"""A throw-away certificate authority for TLS tests, made with the ``openssl`` command line."""

from __future__ import annotations

import subprocess
from pathlib import Path


def _openssl(*args: str, cwd: Path) -> None:
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True)


def _leaf(certs: Path, name: str, cn: str, san: str) -> None:
    _openssl("req", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256", "-nodes", "-keyout",
             f"{name}.key.pem", "-out", f"{name}.csr", "-subj", f"/CN={cn}", cwd=certs)
    (certs / f"{name}.ext").write_text(f"subjectAltName={san}\nbasicConstraints=CA:FALSE\n"
                                       "extendedKeyUsage=serverAuth,clientAuth\n")
    _openssl("x509", "-req", "-in", f"{name}.csr", "-CA", "ca.pem", "-CAkey", "ca.key.pem", "-CAcreateserial",
             "-out", f"{name}.pem", "-days", "2", "-extfile", f"{name}.ext", cwd=certs)


def make_pki(root: Path, clients: dict[str, str] | None = None) -> Path:
    """``root/certs/``: ``ca.pem``, ``router.pem`` (for localhost/127.0.0.1) and one ``<name>.pem`` per
    ``clients`` entry (name → certificate common name), each with its ``.key.pem``."""
    certs = root / "certs"
    certs.mkdir(parents=True, exist_ok=True)
    _openssl("req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256", "-nodes", "-keyout",
             "ca.key.pem", "-out", "ca.pem", "-days", "2", "-subj", "/CN=CuffGuard test CA",
             "-addext", "basicConstraints=critical,CA:TRUE", "-addext", "keyUsage=critical,keyCertSign", cwd=certs)
    _leaf(certs, "router", "router", "DNS:localhost,IP:127.0.0.1")
    for name, cn in (clients or {}).items():
        _leaf(certs, name, cn, f"DNS:{cn}")
    return certs
