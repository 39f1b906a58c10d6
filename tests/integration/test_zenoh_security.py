"""The secure Zenoh deployment, for real: mutual TLS and the router's access control.

The router runs in this process with ``deploy/zenoh-router.secure.json5`` (only the listen
port and the certificate paths changed), the certificates come from ``deploy/make-certs.sh``,
and the service is the real process connected to the router as a client over TLS. A cart with
the cart certificate streams and is stored; a session with another certificate of the same CA
is refused by the access control; one without a certificate cannot connect at all.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest
import zenoh

from clients.local_service import LocalService, free_port
from clients.rest import ScanCloudClient
from clients.stream import CartPublisher, SurveyEvents, open_session
from schemas.api import SurveyCreate
from schemas.zenoh_config import ZenohTls
from tests.conftest import REPO

pytestmark = pytest.mark.skipif(shutil.which("openssl") is None, reason="needs openssl")
ROUTER_CONFIG = REPO / "deploy" / "zenoh-router.secure.json5"


@pytest.fixture(scope="module")
def certs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("certs")
    subprocess.run(["sh", str(REPO / "deploy" / "make-certs.sh"), str(out), "2"], check=True)
    # a certificate of the same CA with a name the access control does not know
    key, csr, pem, ext = (out / f"intruder{s}" for s in ("-key.pem", ".csr", ".pem", ".ext"))
    ext.write_text("subjectAltName=DNS:localhost\nextendedKeyUsage=clientAuth\n")
    subprocess.run(
        ["openssl", "req", "-newkey", "rsa:2048", "-nodes", "-keyout", str(key), "-out",
         str(csr), "-subj", "/CN=intruder"],
        check=True, capture_output=True,
    )  # fmt: skip
    subprocess.run(
        ["openssl", "x509", "-req", "-in", str(csr), "-CA", str(out / "ca.pem"), "-CAkey",
         str(out / "ca-key.pem"), "-CAcreateserial", "-out", str(pem), "-days", "2",
         "-extfile", str(ext)],
        check=True, capture_output=True,
    )  # fmt: skip
    return out


def _tls(certs: Path, name: str | None) -> ZenohTls:
    if name is None:
        return ZenohTls(str(certs / "ca.pem"))
    return ZenohTls(
        str(certs / "ca.pem"), str(certs / f"{name}.pem"), str(certs / f"{name}-key.pem")
    )


@pytest.fixture(scope="module")
def router(certs: Path):
    """The compose router's configuration, on a loopback port with these certificates."""
    port = free_port()
    conf = zenoh.Config.from_file(str(ROUTER_CONFIG))
    conf.insert_json5("listen/endpoints", json.dumps([f"tls/127.0.0.1:{port}"]))
    for key, value in {
        "root_ca_certificate": certs / "ca.pem",
        "listen_certificate": certs / "zenoh-router.pem",
        "listen_private_key": certs / "zenoh-router-key.pem",
    }.items():
        conf.insert_json5(f"transport/link/tls/{key}", json.dumps(str(value)))
    session = zenoh.open(conf)
    yield f"tls/localhost:{port}"
    session.close()


@pytest.fixture(scope="module")
def service(router: str, certs: Path, tmp_path_factory: pytest.TempPathFactory):
    tmp = tmp_path_factory.mktemp("secure-service")
    env = {
        "SCANCLOUD_ZENOH_MODE": "client",
        "SCANCLOUD_ZENOH_TLS_ROOT_CA": str(certs / "ca.pem"),
        "SCANCLOUD_ZENOH_TLS_CERTIFICATE": str(certs / "scancloud-service.pem"),
        "SCANCLOUD_ZENOH_TLS_PRIVATE_KEY": str(certs / "scancloud-service-key.pem"),
    }
    svc = LocalService(tmp / "data", log_path=tmp / "service.log", env=env, zenoh_connect=[router])
    svc.start().wait_ready()
    with ScanCloudClient(svc.url) as api:
        api.create_survey(SurveyCreate(id="secure"))
    yield svc
    svc.stop()


def test_a_cart_with_its_certificate_streams_over_tls(router, certs, service, frame_factory):
    session = open_session(connect=[router], mode="client", tls=_tls(certs, "cart"))
    try:
        with SurveyEvents(session, "secure") as events:
            pub = CartPublisher(session, "secure", "c1")
            assert pub.wait_for_subscriber(timeout_s=20)
            for i in range(5):
                pub.publish(frame_factory(survey="secure", cart="c1", seq0=10 * i, n=10))
            assert events.wait_stored("c1", 50, timeout_s=30)  # the events came back, too
    finally:
        session.close()
    with ScanCloudClient(service.url) as api:
        assert api.count_ascans("secure", "c1", 0, 49) == 50


def test_another_certificate_of_the_same_ca_is_refused_by_the_acl(
    router, certs, service, frame_factory
):
    session = open_session(connect=[router], mode="client", tls=_tls(certs, "intruder"))
    try:
        pub = CartPublisher(session, "secure", "c2")
        assert not pub.wait_for_subscriber(timeout_s=3)  # never told of the ingest
        pub.publish(frame_factory(survey="secure", cart="c2", n=10))  # and its put is dropped
    finally:
        session.close()
    with ScanCloudClient(service.url) as api:
        assert api.count_ascans("secure", "c2", 0, 9) == 0


def test_no_client_certificate_no_session(router, certs) -> None:
    with pytest.raises(zenoh.ZError):
        open_session(connect=[router], mode="client", tls=_tls(certs, None)).close()
    with pytest.raises(zenoh.ZError):  # plain TCP to the TLS port
        open_session(connect=[router.replace("tls/", "tcp/")], mode="client").close()
