"""``nutri-atlas data fetch``: download official USDA archives, verify them and unpack into the data directory.

Each manifest entry names an archive URL, the folder it unpacks into (relative to the data directory),
and its SHA-256 where one is pinned. A pinned checksum must match, or the download is discarded. Where no
checksum is pinned, the archive's own integrity (zip CRCs) is tested and its SHA-256 is recorded in
``SHA256SUMS`` in the target folder, so a later fetch detects a changed file. Downloads go to a temporary
name and unpack into a temporary folder, then move into place: an interrupted fetch leaves no partial files.
"""
from __future__ import annotations

import hashlib
import json
import shutil
import tempfile
import urllib.request
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator
from urllib.parse import urlsplit

from tqdm.auto import tqdm

DEFAULT_MANIFEST = Path(__file__).with_name("usda_archives.json")


@dataclass
class Archive:
    name: str
    url: str
    target: str
    sha256: str | None = None
    strip_components: int = 0
    kind: str = "zip"          # "zip" (unpacked) or "file" (placed as is)


def load_manifest(path: str | Path | None = None) -> list[Archive]:
    """Read a manifest (a JSON list of archive objects); the built-in one lists the USDA releases used here."""
    p = Path(path) if path else DEFAULT_MANIFEST
    if not p.exists():
        raise FileNotFoundError(f"Fetch manifest {p} not found.")
    return [Archive(**entry) for entry in json.loads(p.read_text())]


def sha256_of(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _rebase(url: str, base_url: str | None) -> str:
    if not base_url:
        return url
    return base_url.rstrip("/") + "/" + Path(urlsplit(url).path).name


def download(url: str, dest: Path, timeout: float = 60.0) -> None:
    """Stream ``url`` to ``dest`` via a temporary file, with a progress bar."""
    dest.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile(dir=dest.parent, prefix=f".{dest.name}.", delete=False) as tmp:
        tmp_path = Path(tmp.name)
        try:
            with urllib.request.urlopen(url, timeout=timeout) as resp:
                total = int(resp.headers.get("Content-Length") or 0) or None
                with tqdm(total=total, unit="B", unit_scale=True, desc=dest.name, leave=False) as bar:
                    for chunk in iter(lambda: resp.read(1 << 16), b""):
                        tmp.write(chunk)
                        bar.update(len(chunk))
        except BaseException:
            tmp.close()
            tmp_path.unlink(missing_ok=True)
            raise
    tmp_path.replace(dest)


def _recorded_sums(folder: Path) -> dict[str, str]:
    f = folder / "SHA256SUMS"
    if not f.exists():
        return {}
    return {name: digest for digest, name in (line.split(maxsplit=1) for line in f.read_text().splitlines() if line.strip())}


def _record_sum(folder: Path, name: str, digest: str) -> None:
    sums = _recorded_sums(folder)
    sums[name] = digest
    (folder / "SHA256SUMS").write_text("".join(f"{d}  {n}\n" for n, d in sorted(sums.items())))


def unpack(archive: Path, target: Path, strip_components: int = 0) -> list[str]:
    """Unpack a zip into ``target`` (via a temporary folder); returns the files written."""
    with zipfile.ZipFile(archive) as zf:
        bad = zf.testzip()
        if bad is not None:
            raise ValueError(f"{archive}: member {bad} fails its CRC check; the download is corrupt.")
        with tempfile.TemporaryDirectory(dir=target.parent, prefix=f".{target.name}.") as tmpdir:
            written = []
            for info in zf.infolist():
                if info.is_dir():
                    continue
                parts = Path(info.filename).parts[strip_components:]
                if not parts or ".." in parts or Path(info.filename).is_absolute():
                    continue
                out = Path(tmpdir, *parts)
                out.parent.mkdir(parents=True, exist_ok=True)
                with zf.open(info) as src, open(out, "wb") as dst:
                    shutil.copyfileobj(src, dst)
                written.append(str(Path(*parts)))
            target.mkdir(parents=True, exist_ok=True)
            for rel in written:
                dest = target / rel
                dest.parent.mkdir(parents=True, exist_ok=True)
                Path(tmpdir, rel).replace(dest)
    return written


def fetch_archive(a: Archive, data_dir: Path, base_url: str | None = None) -> str:
    """Fetch, verify and unpack one archive; returns a one-line report."""
    target = Path(data_dir) / a.target
    target.mkdir(parents=True, exist_ok=True)
    url = _rebase(a.url, base_url)
    fname = Path(urlsplit(url).path).name
    with tempfile.TemporaryDirectory(dir=target, prefix=".fetch.") as tmpdir:
        local = Path(tmpdir) / fname
        download(url, local)
        digest = sha256_of(local)
        if a.sha256 and digest != a.sha256.lower():
            raise ValueError(f"{a.name}: SHA-256 of {url} is {digest}, expected {a.sha256}; "
                             "the file is corrupt or has changed upstream. Nothing was unpacked.")
        known = _recorded_sums(target).get(fname)
        if not a.sha256 and known and known != digest:
            raise ValueError(f"{a.name}: SHA-256 {digest} differs from the one recorded at an earlier fetch ({known}) "
                             f"in {target / 'SHA256SUMS'}; remove that line to accept the new release.")
        if a.kind == "zip":
            files = unpack(local, target, a.strip_components)
        else:
            local.replace(target / fname)
            files = [fname]
        _record_sum(target, fname, digest)
    how = "checksum verified" if a.sha256 else ("matches earlier fetch" if known else "no pinned checksum; SHA-256 recorded")
    return f"{a.name}: {len(files)} file(s) into {target} ({how}: {digest[:12]}…)"


def fetch_all(manifest: list[Archive], data_dir: Path, base_url: str | None = None,
              only: list[str] | None = None) -> Iterator[str]:
    """Fetch every archive of ``manifest`` (or those named in ``only``)."""
    chosen = [a for a in manifest if not only or a.name in only]
    if only and len(chosen) != len(set(only)):
        unknown = set(only) - {a.name for a in manifest}
        raise ValueError(f"Unknown archive name(s) {sorted(unknown)}; known: {[a.name for a in manifest]}")
    for a in chosen:
        yield fetch_archive(a, Path(data_dir), base_url)
