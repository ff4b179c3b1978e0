"""GRBL 1.1 as it answers: its error and alarm codes, its settings, its status reports.

The facts here are GRBL 1.1's documented interface (its ``doc/csv`` tables and its
interface notes), written in this project's words. Both the driver and the virtual
controller use them, so the two cannot drift apart.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

__all__ = [
    "ALARMS",
    "DEFAULT_SETTINGS",
    "ERRORS",
    "SETTING_NAMES",
    "Report",
    "parse_setting",
    "parse_status",
]

#: ``error:N`` -> what it means (GRBL 1.1, all of them).
ERRORS = {
    1: "a G-code word consists of a letter and a value, and the letter was not found",
    2: "a numeric value is missing or badly formatted",
    3: "a '$' system command was not recognised or is not supported",
    4: "a negative value was given where a positive one is expected",
    5: "homing is not enabled in the settings ($22=0)",
    6: "the step pulse time must be at least 3 us ($0)",
    7: "an EEPROM read failed; the settings were restored to their defaults",
    8: "a '$' command needs GRBL to be idle",
    9: "G-code is locked out during an alarm or a jog (unlock with $X or home with $H)",
    10: "soft limits cannot be enabled without homing ($20 needs $22=1)",
    11: "the line is longer than GRBL takes (80 characters); it was not executed",
    12: "a '$' setting would make the step rate exceed what GRBL supports",
    13: "the safety door is open",
    14: "the build info or a startup line is longer than the EEPROM can hold",
    15: "the jog target exceeds the machine's travel; the jog was ignored",
    16: "a jog command has no '=' or contains prohibited G-code",
    17: "laser mode needs PWM output",
    20: "an unsupported or invalid G-code command",
    21: "more than one G-code command from the same modal group in one block",
    22: "the feed rate has not been set",
    23: "a G-code command in the block needs an integer value",
    24: "more than one G-code command in the block needs axis words",
    25: "a G-code word is repeated in the block",
    26: "a G-code command (or the modal state) needs axis words and the block has none",
    27: "the line number (N) is out of range",
    28: "a G-code command is missing a required value word (P or L)",
    29: "work coordinate systems G59.1 to G59.3 are not supported",
    30: "G53 is allowed only with G0 and G1",
    31: "the block has axis words that no command in it uses",
    32: "a G2/G3 arc needs at least one axis word in its plane",
    33: "the motion target is invalid",
    34: "the arc's radius is invalid",
    35: "a G2/G3 arc needs at least one offset word in its plane",
    36: "the block has unused value words",
    37: "a G43.1 tool length offset may only be on the tool length axis",
    38: "the tool number is larger than GRBL supports",
}

#: ``ALARM:N`` -> what it means (GRBL 1.1, all of them).
ALARMS = {
    1: "a hard limit was triggered: the position is likely lost, re-home",
    2: "the motion target exceeds the machine's travel (soft limit); the position is kept",
    3: "reset while in motion: the position is likely lost, re-home",
    4: "probe fail: the probe was not in its expected state at the start",
    5: "probe fail: the probe did not make contact within the programmed travel",
    6: "homing fail: the homing cycle was reset",
    7: "homing fail: the safety door was opened during homing",
    8: "homing fail: pulling off did not clear the limit switch",
    9: "homing fail: the limit switch was not found within the search distance",
    10: "homing fail: the second switch of a dual axis was not found",
}

#: GRBL 1.1's stock settings (``$$`` on a fresh board), number -> value.
DEFAULT_SETTINGS = {
    0: 10.0,
    1: 25.0,
    2: 0.0,
    3: 0.0,
    4: 0.0,
    5: 0.0,
    6: 0.0,
    10: 1.0,
    11: 0.010,
    12: 0.002,
    13: 0.0,
    20: 0.0,
    21: 0.0,
    22: 0.0,
    23: 0.0,
    24: 25.0,
    25: 500.0,
    26: 250.0,
    27: 1.0,
    30: 1000.0,
    31: 0.0,
    32: 0.0,
    100: 250.0,
    101: 250.0,
    102: 250.0,
    110: 500.0,
    111: 500.0,
    112: 500.0,
    120: 10.0,
    121: 10.0,
    122: 10.0,
    130: 200.0,
    131: 200.0,
    132: 200.0,
}

#: What each setting is (with its unit), for messages.
SETTING_NAMES = {
    0: "step pulse time, us",
    1: "step idle delay, ms",
    2: "step pulse invert mask",
    3: "step direction invert mask",
    4: "invert step enable",
    5: "invert limit pins",
    6: "invert probe pin",
    10: "status report options mask (1: MPos, else WPos; 2: buffer state)",
    11: "junction deviation, mm",
    12: "arc tolerance, mm",
    13: "report in inches",
    20: "soft limits enable",
    21: "hard limits enable",
    22: "homing cycle enable",
    23: "homing direction invert mask",
    24: "homing locate feed rate, mm/min",
    25: "homing search seek rate, mm/min",
    26: "homing switch debounce delay, ms",
    27: "homing switch pull-off distance, mm",
    30: "maximum spindle speed, RPM",
    31: "minimum spindle speed, RPM",
    32: "laser mode enable",
    100: "X steps per mm",
    101: "Y steps per mm",
    102: "Z steps per mm",
    110: "X maximum rate, mm/min",
    111: "Y maximum rate, mm/min",
    112: "Z maximum rate, mm/min",
    120: "X acceleration, mm/s^2",
    121: "Y acceleration, mm/s^2",
    122: "Z acceleration, mm/s^2",
    130: "X maximum travel, mm",
    131: "Y maximum travel, mm",
    132: "Z maximum travel, mm",
}

_SETTING = re.compile(r"\$(\d+)=([-+]?\d*\.?\d+)")


def parse_setting(line: str) -> tuple[int, float] | None:
    """``$n=value`` -> (n, value); None for any other line."""
    m = _SETTING.fullmatch(line.strip())
    return (int(m[1]), float(m[2])) if m else None


@dataclass(frozen=True)
class Report:
    """One ``<...>`` status report: the state (and sub-state), and whatever fields it had.

    ``mpos``/``wpos``: the one position it gave (GRBL 1.1 sends one, by ``$10``);
    ``wco``: the work offset if the report carried it; ``fields``: every field by name.
    """

    state: str
    substate: int | None
    mpos: tuple[float, ...] | None
    wpos: tuple[float, ...] | None
    wco: tuple[float, ...] | None
    fields: dict


def _floats(text: str) -> tuple[float, ...]:
    return tuple(float(v) for v in text.split(","))


def parse_status(line: str) -> Report | None:
    """A GRBL 1.1 status report.

    Whatever its fields and their order (None if the line is not one). The state comes
    first, a position second; every other field (``WCO``, ``FS``/``F``, ``Ov``, ``Pn``,
    ``Bf``, ``Ln``, ``A``) may or may not be there, in any order.
    """
    line = line.strip()
    if not (line.startswith("<") and line.endswith(">")):
        return None
    parts = line[1:-1].split("|")
    state, _, sub = parts[0].partition(":")
    if not state.isalpha():
        return None
    fields = {}
    for p in parts[1:]:
        name, sep, value = p.partition(":")
        if not sep:
            return None
        fields[name] = value
    try:
        mpos = _floats(fields["MPos"]) if "MPos" in fields else None
        wpos = _floats(fields["WPos"]) if "WPos" in fields else None
        wco = _floats(fields["WCO"]) if "WCO" in fields else None
    except ValueError:
        return None
    if mpos is None and wpos is None:
        return None
    return Report(state, int(sub) if sub.isdigit() else None, mpos, wpos, wco, fields)
