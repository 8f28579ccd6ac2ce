"""`gcs signing setup` and `gcs signing remove`: a vehicle's MAVLink 2 signing key, checked on it.

After `setup`, give the same `--signing-key` to every other command that talks to the vehicle.
"""

from __future__ import annotations

import argparse

from gcs.commands.argtypes import SECONDS
from gcs.vehicle_signing import install_key, remove_key


def cmd_setup(args: argparse.Namespace) -> int:
    outcome = install_key(args.connect, args.signing_key, timeout_s=args.connect_timeout,
                          old_passphrase=args.old_key)
    print(f"Vehicle {outcome.vehicle.sysid} ({outcome.vehicle.autopilot}) holds the signing key and signs "
          f"with it (verified from its signed heartbeat on {args.connect}). Give --signing-key to every "
          "command that talks to it from now on.")
    if outcome.vehicle.autopilot == "ardupilot":
        print("Note: ArduPilot still takes unsigned messages on its SERIAL0 port (its secure channel, "
              "USB on a flight controller); every other link needs the key.")
    return 0


def cmd_remove(args: argparse.Namespace) -> int:
    outcome = remove_key(args.connect, args.signing_key, timeout_s=args.connect_timeout)
    print(f"Vehicle {outcome.vehicle.sysid} ({outcome.vehicle.autopilot}) no longer signs "
          f"(verified: its heartbeats on {args.connect} arrive unsigned).")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add this module's sub-commands to the `gcs` parser."""
    p = sub.add_parser("signing", help="put a MAVLink 2 signing key on the vehicle, or take it off")
    actions = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    for name, func, text in (("setup", cmd_setup, "send the key (SETUP_SIGNING) and check the vehicle signs"),
                             ("remove", cmd_remove, "clear the vehicle's key and check it stops signing")):
        q = actions.add_parser(name, help=text)
        q.add_argument("--connect", required=True, metavar="URL", help="tcp:HOST:PORT, udpin:HOST:PORT, ...")
        q.add_argument("--signing-key", required=True, metavar="PASSPHRASE",
                       help="the passphrase (its SHA-256 is the key, as MAVProxy's `signing setup`)")
        q.add_argument("--connect-timeout", type=SECONDS, default=10.0, metavar="S",
                       help="seconds to wait for the vehicle's heartbeat")
        if name == "setup":
            q.add_argument("--old-key", metavar="PASSPHRASE",
                           help="the key the vehicle holds now, to replace it")
        q.set_defaults(func=func)
