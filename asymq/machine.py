"""What this machine is, as a run records it and as the layers ask it: the CPU's model (and x86
family/model), its usable cores, and whether it has bf16 matrix instructions. Read from
/proc/cpuinfo; no torch."""

from __future__ import annotations

import os
import platform
from pathlib import Path
from typing import Any


def cpuinfo(text: str | None = None) -> dict[str, str]:
    """The first value of each field of /proc/cpuinfo (or of ``text``); empty where it can't be read."""
    if text is None:
        try:
            text = Path("/proc/cpuinfo").read_text()
        except OSError:
            return {}
    fields: dict[str, str] = {}
    for line in text.splitlines():
        key, sep, value = line.partition(":")
        if sep:
            fields.setdefault(key.strip(), value.strip())
    return fields


def cpu_name() -> str:
    return cpuinfo().get("model name") or platform.processor() or "unknown CPU"


def cpu_id(text: str | None = None) -> str | None:
    """An x86 CPU's family and model from /proc/cpuinfo (or ``text``), as "25/17"; None elsewhere. One
    model name covers generations that train at very different speeds and round differently (an
    "AMD EPYC" is a Zen 1, 3, 4 or 5: docs/benchmarks.md#campaign-pace)."""
    info = cpuinfo(text)
    return f"{info['cpu family']}/{info['model']}" if "cpu family" in info and "model" in info else None


BF16_FLAGS = ("amx_bf16", "avx512_bf16", "bf16")  # x86 AMX and AVX-512 (cpuinfo "flags"); Arm ("Features")


def native_bf16(text: str | None = None) -> bool | None:
    """Whether this CPU has bf16 matrix instructions (x86: AMX-BF16 or AVX512-BF16; Arm: BF16), by
    /proc/cpuinfo's flags (or ``text``'s); None where they can't be read. Without them torch's bf16
    kernels are scalar loops, and asymq's bf16 layers multiply as fp32 instead (nets.BF16_AS_FP32)."""
    info = cpuinfo(text)
    flags = info.get("flags", info.get("Features"))
    return None if flags is None else any(f in flags.split() for f in BF16_FLAGS)


EMULATED_BF16 = (
    "this CPU ({cpu}) has neither AMX-BF16 nor AVX512-BF16 (no amx_bf16 or avx512_bf16 among "
    "lscpu's flags), so bf16 layers multiply their bf16 operands as fp32 tensors, with bf16's "
    "rounding and a little under fp32's speed (docs/benchmarks.md#bf16-without-bf16-instructions)"
)


def machine() -> dict[str, Any]:
    """Where a segment of a run trained: host, CPU model (and x86 family/model), usable cores, and
    whether the CPU has bf16 instructions (without them a bf16 layer multiplies as fp32: nets.py)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    ident, bf16 = cpu_id(), native_bf16()
    return {
        "host": platform.node(),
        "cpu": cpu_name(),
        **({"cpu_id": ident} if ident else {}),
        "cores": cores,
        **({"bf16_instructions": bf16} if bf16 is not None else {}),
    }
