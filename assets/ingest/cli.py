"""``nutri-atlas data fetch``: registered into the command line by the ``nutri_atlas.commands`` entry point."""
from __future__ import annotations

import argparse


def _data_fetch(args: argparse.Namespace) -> int:
    from assets.ingest.fetch import fetch_all, load_manifest
    from runtime.config import data_dir

    manifest = load_manifest(args.manifest)
    target = args.data_dir or data_dir()
    for line in fetch_all(manifest, target, base_url=args.base_url, only=args.only):
        print(line)
    return 0


def register(sub) -> None:
    """Add ``data fetch`` to the ``nutri-atlas`` subcommands."""
    data = sub.add_parser("data", help="data sets").add_subparsers(dest="action", required=True)
    f = data.add_parser("fetch", help="download the official USDA archives, verify and unpack them")
    f.add_argument("--data-dir", default=None, help="target data directory (default NUTRI_ATLAS_DATA_DIR)")
    f.add_argument("--manifest", default=None, help="JSON manifest of archives (default: the built-in USDA list)")
    f.add_argument("--base-url", default=None, help="replace each archive URL's host and folder (mirrors, tests)")
    f.add_argument("--only", action="append", default=None, help="fetch only this archive name (repeatable)")
    f.set_defaults(func=_data_fetch)
