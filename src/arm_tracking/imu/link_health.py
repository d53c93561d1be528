"""Health of one IMU link for diagnostics: level and message from the link's state and counters.

ERROR while the device is away (or configuring after a failure); WARN when connected but silent
for ``stale_after_s``, or when the last period brought new device errors (e.g. 0x29 data
overflow: baud too low), new dropped samples, new checksum errors or sensor clipping; else OK.
Counters are cumulative; the assessment looks at what changed since the previous call.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

OK = 'ok'
WARN = 'warn'
ERROR = 'error'


def _total(value: Any) -> int:
    if isinstance(value, Mapping):
        return sum(int(v) for v in value.values())
    return int(value or 0)


@dataclass
class LinkHealth:
    stale_after_s: float = 1.0
    _previous: dict[str, int] = field(default_factory=dict)

    def assess(
        self,
        state: str,
        last_error: str,
        seconds_since_sample: float,
        rate_hz: float,
        stats: Mapping[str, Any],
    ) -> tuple[str, str]:
        totals = {
            k: _total(stats.get(k))
            for k in ('device_errors', 'dropped_samples', 'checksum_errors', 'clipped_samples')
        }
        new = {k: v - self._previous.get(k, 0) for k, v in totals.items()}
        self._previous = totals
        if state == 'connecting' and not last_error:
            return WARN, 'connecting'
        if state != 'streaming':
            return ERROR, last_error or state
        if seconds_since_sample > self.stale_after_s:
            return WARN, f'no samples for {seconds_since_sample:.1f} s'
        if new['device_errors'] > 0:
            return WARN, 'device reported errors: ' + ', '.join(stats.get('device_errors') or {})
        if new['clipped_samples'] > 0:
            return WARN, f'sensor clipping in {new["clipped_samples"]} samples'
        if new['dropped_samples'] > 0 or new['checksum_errors'] > 0:
            return WARN, (
                f'{new["dropped_samples"]} samples dropped, '
                f'{new["checksum_errors"]} checksum errors since the last report'
            )
        return OK, f'streaming at {rate_hz:.0f} Hz'
