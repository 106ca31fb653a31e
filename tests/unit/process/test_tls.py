"""The run's TLS files (swarm.process.tls): a CA of its own, server certificates for the names asked, kept private,
re-issued when the names change, refused with one clear line when they cannot be made; and the Zenoh config that
uses them."""

from __future__ import annotations

import stat

import pytest

from swarm.process.tls import (
    TlsError,
    client_files,
    endpoint_names,
    ensure_server_certificate,
    host_names,
    tls_endpoint,
)

x509 = pytest.importorskip("cryptography.x509")


def names_in(path) -> set[str]:
    certificate = x509.load_pem_x509_certificate(path.read_bytes())
    alternative = certificate.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    return {*alternative.get_values_for_type(x509.DNSName), *map(str, alternative.get_values_for_type(x509.IPAddress))}


def test_a_server_certificate_is_signed_by_the_runs_ca_for_the_names_asked(tmp_path):
    files = ensure_server_certificate(tmp_path, "lab", "world", ["10.0.0.5", "world.lab"])
    assert files.ca == tmp_path / "tls" / "ca.pem"
    assert names_in(files.certificate) == {"10.0.0.5", "world.lab"}
    ca = x509.load_pem_x509_certificate(files.ca.read_bytes())
    server = x509.load_pem_x509_certificate(files.certificate.read_bytes())
    server.verify_directly_issued_by(ca)  # raises if not
    assert ca.extensions.get_extension_for_class(x509.BasicConstraints).value.ca
    assert not server.extensions.get_extension_for_class(x509.BasicConstraints).value.ca


def test_every_file_is_private_and_the_ca_key_is_kept_apart(tmp_path):
    files = ensure_server_certificate(tmp_path, "lab", "router", ["127.0.0.1"])
    ca_key = tmp_path / "ca" / "ca-key.pem"
    for path in (files.ca, files.certificate, files.key, ca_key):
        assert stat.S_IMODE(path.stat().st_mode) == 0o600, path
    assert not (tmp_path / "tls" / "ca-key.pem").exists()  # tls/ is what other hosts get; the CA key is not in it
    assert sorted(p.name for p in (tmp_path / "tls").iterdir()) == ["ca.pem", "router-key.pem", "router.pem"]


def test_a_certificate_is_kept_while_its_names_do_and_reissued_when_they_change(tmp_path):
    first = ensure_server_certificate(tmp_path, "lab", "world", ["10.0.0.5"])
    kept = first.certificate.read_bytes()
    ca = first.ca.read_bytes()
    ensure_server_certificate(tmp_path, "lab", "world", ["10.0.0.5"])
    assert first.certificate.read_bytes() == kept
    ensure_server_certificate(tmp_path, "lab", "world", ["10.0.0.6"])
    assert names_in(first.certificate) == {"10.0.0.6"} and first.ca.read_bytes() == ca  # same CA: agents unchanged


def test_without_the_ca_key_a_certificate_for_new_names_is_refused_in_one_line(tmp_path):
    ensure_server_certificate(tmp_path, "lab", "world", ["10.0.0.5"])
    (tmp_path / "ca" / "ca-key.pem").unlink()
    assert ensure_server_certificate(tmp_path, "lab", "world", ["10.0.0.5"]).certificate.is_file()  # still fine
    with pytest.raises(TlsError, match=r"world\.pem is not for 10\.0\.0\.9, and the CA key to issue one"):
        ensure_server_certificate(tmp_path, "lab", "world", ["10.0.0.9"])
    with pytest.raises(TlsError, match=r"router\.pem or its key router-key\.pem is missing"):
        ensure_server_certificate(tmp_path, "lab", "router", ["10.0.0.9"])


def test_a_client_needs_the_ca_beside_its_credentials(tmp_path):
    with pytest.raises(TlsError, match=r"tls/ca\.pem: no CA certificate"):
        client_files(tmp_path / "robot-a.json")
    ensure_server_certificate(tmp_path, "lab", "world", ["127.0.0.1"])
    (tmp_path / "robot-a.json").write_text("{}")
    assert client_files(tmp_path / "robot-a.json").ca == tmp_path / "tls" / "ca.pem"
    assert client_files(tmp_path).certificate is None  # a client presents none: its login proves it


def test_host_names_are_addresses_or_dns_names():
    assert host_names("10.0.0.5, world.lab,::1") == ["10.0.0.5", "world.lab", "::1"]
    for bad in ("world lab", "-x.lab", "a_b", ",", "x" * 64):
        with pytest.raises(TlsError):
            host_names(bad)


def test_names_default_to_the_listen_host_or_loopback():
    assert endpoint_names(["tls/10.0.0.5:7447"]) == ["10.0.0.5"]
    assert endpoint_names(["tls/0.0.0.0:7447"]) == ["127.0.0.1", "localhost", "::1"]
    assert endpoint_names(["tls/[::]:7447"]) == ["127.0.0.1", "localhost", "::1"]
    assert endpoint_names([]) == ["127.0.0.1", "localhost", "::1"]
    assert endpoint_names(["tls/world.lab:7447", "tls/10.0.0.5:7447"]) == ["world.lab", "10.0.0.5"]


def test_tls_endpoints():
    assert tls_endpoint("tcp/10.0.0.5:7447") == "tls/10.0.0.5:7447"
    assert tls_endpoint("tls/world.lab:7447") == "tls/world.lab:7447"
    with pytest.raises(TlsError, match="TLS runs over TCP"):
        tls_endpoint("udp/10.0.0.5:7447")
