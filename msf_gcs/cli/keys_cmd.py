"""``msf-gcs keys create --name N --scopes read,plan,fly [--db URL]``, ``keys list``, ``keys revoke ID``.

``create`` prints the key once; the database keeps only its SHA-256.
"""

from __future__ import annotations

import argparse
import os
from typing import Any

from msf_gcs.cli.common import fail

__all__ = ["register"]


def register(sub: Any) -> None:
    parser = sub.add_parser("keys", help="create, list or revoke API keys of the service")
    actions = parser.add_subparsers(dest="action", required=True, parser_class=type(parser))
    create = actions.add_parser("create", help="create a key and print it once")
    create.add_argument("--name", required=True, help="who or what uses the key")
    create.add_argument("--scopes", default="read", help="comma-separated: read, plan, fly, admin (default read)")
    listing = actions.add_parser("list", help="list keys (never the keys themselves)")
    revoke = actions.add_parser("revoke", help="revoke a key by id")
    revoke.add_argument("id", help="the key's id (from 'keys list')")
    for p in (create, listing, revoke):
        p.add_argument("--db", default=None, help="database URL (default $MSF_GCS_DB_URL or sqlite:///msf-gcs.db)")
    create.set_defaults(handler=run_create)
    listing.set_defaults(handler=run_list)
    revoke.set_defaults(handler=run_revoke)


def _store(args: argparse.Namespace) -> Any:
    from msf_gcs.store import Store, migrate, open_engine

    engine = open_engine(args.db or os.environ.get("MSF_GCS_DB_URL", "sqlite:///msf-gcs.db"))
    migrate(engine)
    return Store(engine)


def run_create(args: argparse.Namespace) -> int:
    from msf_gcs.api.security import generate_key, hash_key, parse_scopes

    name = args.name.strip()
    if not name or len(name) > 200:
        fail("--name: must be 1 to 200 characters")
        return 2
    try:
        scopes = parse_scopes(args.scopes)
        store = _store(args)
    except ValueError as error:
        fail(str(error))
        return 2
    key = generate_key()
    row = store.add_api_key(name, hash_key(key), scopes)
    print(key)
    print(f"created key {row.id} '{name}' with scopes {','.join(sorted(scopes))}; it is shown only this once")
    return 0


def run_list(args: argparse.Namespace) -> int:
    try:
        store = _store(args)
    except ValueError as error:
        fail(str(error))
        return 2
    for row in store.list_api_keys():
        state = f"revoked {row.revoked_at}" if row.revoked_at else "active"
        print(f"{row.id}  {row.name}  {','.join(sorted(row.scopes))}  created {row.created_at}  {state}")
    return 0


def run_revoke(args: argparse.Namespace) -> int:
    try:
        store = _store(args)
    except ValueError as error:
        fail(str(error))
        return 2
    if not store.revoke_api_key(args.id):
        fail(f"id: no active key {args.id!r}")
        return 2
    print(f"revoked key {args.id}")
    return 0
