"""TLS for a run across hosts: a certificate authority of the run's own and a server certificate for each process
that listens (the world, a router), kept beside the run's credentials (docs/security.md, "TLS across hosts").

The certificate authenticates the server, the run's usrpwd login authenticates the client (Zenoh's design: no client
certificates). Layout, in the run's credentials directory::

    tls/ca.pem                    the CA certificate: every host needs it (clients check the server with it)
    tls/<role>.pem, <role>-key.pem  the world's (or router's) certificate and private key: that host only
    ca/ca-key.pem                 the CA's private key: it issues certificates; never copied to another host

``cryptography`` (the ``tls`` extra) is imported only when a certificate is made.
"""

from __future__ import annotations

import datetime
import ipaddress
import os
import re
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "TlsError",
    "TlsFiles",
    "ca_certificate",
    "client_files",
    "endpoint_names",
    "ensure_server_certificate",
    "host_names",
    "tls_endpoint",
]

TLS_DIR = "tls"
CA_KEY_DIR = "ca"
LOOPBACK = ("127.0.0.1", "localhost", "::1")
CA_YEARS = 10
SERVER_DAYS = 825  # the longest validity common TLS clients accept for a server certificate
_LABEL = re.compile(r"^(?!-)[A-Za-z0-9-]{1,63}(?<!-)$")


class TlsError(ValueError):
    """A certificate, key or host name that cannot be used; the message names the file or the name."""


@dataclass(frozen=True)
class TlsFiles:
    """The files a session's TLS needs: every session checks its peer with ``ca``; a listener also presents
    ``certificate`` (with its private ``key``)."""

    ca: Path
    certificate: Path | None = None
    key: Path | None = None


def _folder(credentials: str | Path) -> Path:
    """The credentials directory of a credentials path (the directory itself, or the one holding the file)."""
    path = Path(credentials)
    return path if path.is_dir() else path.parent


def ca_certificate(credentials: str | Path) -> Path:
    return _folder(credentials) / TLS_DIR / "ca.pem"


def client_files(credentials: str | Path) -> TlsFiles:
    """What a client (an agent, a recorder) needs: the run's CA certificate beside its credentials file."""
    ca = ca_certificate(credentials)
    if not ca.is_file():
        raise TlsError(f"{ca}: no CA certificate (copy tls/ca.pem of the run's credentials directory there)")
    return TlsFiles(ca)


def host_names(text: str) -> list[str]:
    """``10.0.0.5,world.lab``: the names (IP addresses or DNS names) a server certificate is for."""
    names = [name.strip() for name in text.split(",") if name.strip()]
    if not names:
        raise TlsError(f"{text!r}: no host names")
    for name in names:
        if not _is_host_name(name):
            raise TlsError(f"{name!r} is neither an IP address nor a host name")
    return names


def _is_host_name(name: str) -> bool:
    try:
        ipaddress.ip_address(name)
        return True
    except ValueError:
        pass
    return len(name) <= 253 and all(_LABEL.match(label) for label in name.rstrip(".").split("."))


def _host_of(endpoint: str) -> str:
    address = endpoint.split("/", 1)[1].split("#")[0]
    return address.rpartition(":")[0].strip("[]")


def endpoint_names(endpoints: list[str]) -> list[str]:
    """The names a certificate needs when none are given: the hosts of the listen endpoints, or loopback for an
    unspecified address (0.0.0.0 is no name a client connects to)."""
    names: list[str] = []
    for endpoint in endpoints:
        host = _host_of(endpoint)
        if host in ("0.0.0.0", "::", "") or not _is_host_name(host):
            names += [n for n in LOOPBACK if n not in names]
        elif host not in names:
            names.append(host)
    return names or list(LOOPBACK)


def tls_endpoint(endpoint: str) -> str:
    """``tcp/HOST:PORT`` as ``tls/HOST:PORT``; a ``tls/`` endpoint as it is."""
    protocol, _, address = endpoint.partition("/")
    if protocol == "tls":
        return endpoint
    if protocol != "tcp":
        raise TlsError(f"{endpoint}: TLS runs over TCP (give tcp/HOST:PORT or tls/HOST:PORT)")
    return f"tls/{address}"


def _write_private(path: Path, data: bytes) -> None:
    """Written whole (0600), then renamed into place: a process waiting for the file never reads half of it."""
    path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
    partial = path.with_name(f".{path.name}.partial")
    fd = os.open(partial, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "wb") as out:
        out.write(data)
    os.replace(partial, path)


def _name(common_name: str):
    from cryptography import x509
    from cryptography.x509.oid import NameOID

    return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, common_name)])


def _pem_key(key) -> bytes:
    from cryptography.hazmat.primitives import serialization

    return key.private_bytes(
        serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()
    )


def _new_key():
    from cryptography.hazmat.primitives.asymmetric import ec

    return ec.generate_private_key(ec.SECP256R1())


def _make_ca(folder: Path, run_id: str) -> None:
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization

    key = _new_key()
    now = datetime.datetime.now(datetime.UTC)
    certificate = (
        x509.CertificateBuilder()
        .subject_name(_name(f"swarm run {run_id} CA"))
        .issuer_name(_name(f"swarm run {run_id} CA"))
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(now + datetime.timedelta(days=365 * CA_YEARS))
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .add_extension(_key_usage(key_cert_sign=True, crl_sign=True), critical=True)  # it signs certificates only
        .sign(key, hashes.SHA256())
    )
    _write_private(folder / CA_KEY_DIR / "ca-key.pem", _pem_key(key))
    _write_private(folder / TLS_DIR / "ca.pem", certificate.public_bytes(serialization.Encoding.PEM))


def _key_usage(**allowed: bool):
    from cryptography import x509

    uses = ("digital_signature", "content_commitment", "key_encipherment", "data_encipherment", "key_agreement")
    uses += ("key_cert_sign", "crl_sign", "encipher_only", "decipher_only")
    return x509.KeyUsage(**{use: allowed.get(use, False) for use in uses})


def _load_certificate(path: Path):
    from cryptography import x509

    try:
        return x509.load_pem_x509_certificate(path.read_bytes())
    except (OSError, ValueError) as exc:
        raise TlsError(f"{path}: not a PEM certificate ({type(exc).__name__})") from None


def _names_of(certificate) -> set[str]:
    from cryptography import x509

    try:
        alternative = certificate.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    except x509.ExtensionNotFound:
        return set()
    return {*alternative.get_values_for_type(x509.DNSName), *map(str, alternative.get_values_for_type(x509.IPAddress))}


def _alternative_name(name: str):
    from cryptography import x509

    try:
        return x509.IPAddress(ipaddress.ip_address(name))
    except ValueError:
        return x509.DNSName(name)


def _issue(folder: Path, role: str, names: list[str], ca_key_file: Path) -> None:
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.x509.oid import ExtendedKeyUsageOID

    ca = _load_certificate(folder / TLS_DIR / "ca.pem")
    try:
        ca_key = serialization.load_pem_private_key(ca_key_file.read_bytes(), password=None)
    except (OSError, ValueError, TypeError) as exc:
        raise TlsError(f"{ca_key_file}: not the CA's private key ({type(exc).__name__})") from None
    key = _new_key()
    now = datetime.datetime.now(datetime.UTC)
    certificate = (
        x509.CertificateBuilder()
        .subject_name(_name(f"swarm {role} ({names[0]})"))
        .issuer_name(ca.subject)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(now + datetime.timedelta(days=SERVER_DAYS))
        .add_extension(x509.SubjectAlternativeName([_alternative_name(n) for n in names]), critical=False)
        .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        .add_extension(_key_usage(digital_signature=True), critical=True)
        .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH]), critical=False)
        .sign(ca_key, hashes.SHA256())
    )
    _write_private(folder / TLS_DIR / f"{role}-key.pem", _pem_key(key))
    _write_private(folder / TLS_DIR / f"{role}.pem", certificate.public_bytes(serialization.Encoding.PEM))


def ensure_server_certificate(credentials: str | Path, run_id: str, role: str, names: list[str]) -> TlsFiles:
    """The TLS files of ``role`` (``world``, ``router``) in the credentials directory: the run's CA made first if it
    has none, and the role's certificate issued (signed by the CA's key, which must be at hand) when there is none
    or it lacks one of ``names``."""
    folder = _folder(credentials)
    files = TlsFiles(
        folder / TLS_DIR / "ca.pem", folder / TLS_DIR / f"{role}.pem", folder / TLS_DIR / f"{role}-key.pem"
    )
    ca_key = folder / CA_KEY_DIR / "ca-key.pem"
    try:
        if not files.ca.exists() and not ca_key.exists():
            _make_ca(folder, run_id)
        elif not files.ca.is_file():
            raise TlsError(f"{files.ca}: no CA certificate beside the CA key {ca_key}")
        current = files.certificate.is_file() and files.key.is_file()
        if current and set(names) <= _names_of(_load_certificate(files.certificate)):
            return files
        if not ca_key.is_file():
            held = f"is not for {', '.join(names)}" if current else f"or its key {files.key.name} is missing"
            raise TlsError(
                f"{files.certificate} {held}, and the CA key to issue one ({ca_key}) is not here: issue it where the "
                "CA key is (the same command there), then copy it with its key"
            )
        _issue(folder, role, names, ca_key)
    except ImportError:
        raise TlsError("making certificates needs the cryptography package: pip install 'swarm-soma[tls]'") from None
    except OSError as exc:
        raise TlsError(f"{folder / TLS_DIR}: {exc.strerror}") from None
    return files
