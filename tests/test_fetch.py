"""`nutri-atlas data fetch` against a small archive served on loopback."""
from __future__ import annotations

import hashlib
import http.server
import io
import json
import threading
import zipfile
from functools import partial

import pytest

from runtime.cli import main


@pytest.fixture()
def server(tmp_path):
    site = tmp_path / "site"
    site.mkdir()
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr("FoodData_Central_demo/food.csv", "fdc_id,description\n1,Bananas, raw\n")
        zf.writestr("FoodData_Central_demo/nutrient.csv", "id,name\n1008,Energy\n")
    (site / "demo.zip").write_bytes(buf.getvalue())
    (site / "broken.zip").write_bytes(buf.getvalue()[:-40])
    handler = partial(http.server.SimpleHTTPRequestHandler, directory=str(site))
    handler.log_message = lambda *a, **k: None
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    t = threading.Thread(target=httpd.serve_forever, daemon=True)
    t.start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}", hashlib.sha256(buf.getvalue()).hexdigest()
    httpd.shutdown()


def _manifest(tmp_path, url, sha, name="demo.zip"):
    m = tmp_path / "manifest.json"
    m.write_text(json.dumps([{"name": "demo", "url": f"{url}/{name}", "target": "usda/demo",
                              "sha256": sha, "strip_components": 1}]))
    return str(m)


def test_fetch_verifies_and_unpacks(server, tmp_path, capsys):
    url, sha = server
    data = tmp_path / "data"
    assert main(["data", "fetch", "--data-dir", str(data), "--manifest", _manifest(tmp_path, url, sha)]) == 0
    assert (data / "usda/demo/food.csv").read_text().startswith("fdc_id")
    assert "checksum verified" in capsys.readouterr().out
    assert sha in (data / "usda/demo/SHA256SUMS").read_text()


def test_fetch_rejects_wrong_checksum_and_unpacks_nothing(server, tmp_path, capsys):
    url, _ = server
    data = tmp_path / "data"
    rc = main(["data", "fetch", "--data-dir", str(data), "--manifest", _manifest(tmp_path, url, "0" * 64)])
    assert rc == 2
    assert "SHA-256" in capsys.readouterr().err
    assert not (data / "usda/demo/food.csv").exists()


def test_fetch_unpinned_corrupt_zip_fails(server, tmp_path, capsys):
    url, _ = server
    data = tmp_path / "data"
    with pytest.raises(Exception):
        main(["data", "fetch", "--data-dir", str(data), "--manifest", _manifest(tmp_path, url, None, "broken.zip")])
    assert not (data / "usda/demo/food.csv").exists()


def test_fetch_unpinned_records_checksum_then_detects_change(server, tmp_path, capsys):
    url, sha = server
    data = tmp_path / "data"
    man = _manifest(tmp_path, url, None)
    assert main(["data", "fetch", "--data-dir", str(data), "--manifest", man]) == 0
    assert "SHA-256 recorded" in capsys.readouterr().out
    sums = data / "usda/demo/SHA256SUMS"
    sums.write_text(sums.read_text().replace(sha, "f" * 64))
    assert main(["data", "fetch", "--data-dir", str(data), "--manifest", man]) == 2
    assert "differs from the one recorded" in capsys.readouterr().err


def test_builtin_manifest_lists_usda_releases():
    from assets.ingest.fetch import load_manifest

    names = {a.name for a in load_manifest()}
    assert {"sr28", "sr_legacy", "foundation"} <= names
