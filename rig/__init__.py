"""Droplet Rig, host side: wire protocol, serial link, traces, board discovery, CLI.

Importing `rig` registers the `replay://` pyserial URL handler (`rig.protocol_replay`).
"""
__version__ = "0.1.0"

import serial as _serial

if "rig" not in _serial.protocol_handler_packages:
    _serial.protocol_handler_packages.append("rig")
