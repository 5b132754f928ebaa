"""Hand-made force remainders for the force-balance tests (diagnose_structural,
diagnose_balanced_on_top)."""

from __future__ import annotations


def lacking(ext: float, ret: float) -> dict:
    """A force remainder (``remainder.force_remainder``) of ``ext`` / ``ret`` N against the
    motion at the identification rig's two speeds and pressures, a level over the whole
    stroke."""
    out: dict = {"sigma_force_n": 10.0}
    for d, f, v, pa, pb, level in (("extension", ext, 0.112, 4.3e5, 4.3e5, 1.7e3),
                                   ("retraction", ret, 0.172, 9.9e6, 1.64e7, 9.8e4)):
        out[d] = {"force_n": f, "speed_m_s": v, "pressure_a_pa": pa, "pressure_b_pa": pb,
                  "force_level_n": level,
                  "bands": [[0.05 * i, 0.05 * (i + 1), f] for i in range(8)]}
    return out
