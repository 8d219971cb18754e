r"""Craig-Bampton reduction with Adams-style orthonormalisation → :class:`FlexBody`.

Partition the FE dof into boundary ``b`` (the 6 dof of every interface node) and interior ``i``
(thesis eq. 31); the reduction basis ``W`` holds the static constraint modes ``Ψ`` and the
fixed-interface normal modes ``Φ`` (thesis eq. 40), projection gives ``K_cb``, ``M_cb``
(thesis eqs. 41-43), and the Adams orthonormalisation (thesis eqs. 45-47) turns them into the
flex body's modes ``Ψ* = W N`` with a clean rigid-body subspace (the equations in detail:
:mod:`.reduction`). The point, gauge strain and gravity modes of the :class:`FlexBody` are rows
of ``Ψ*`` (:mod:`.build`). One reduction serves every kept-mode count: the n-mode body is cut
from an N-mode one by a dense orthonormalisation alone (the *mode ladder*, :mod:`.ladder`).
Flex bodies and the largest reduction of each model are cached on disk, keyed by every input
and the code itself, checksummed and written atomically (:mod:`.cache`).

**Modules** (each public name below is re-exported here):

* :mod:`.reduction` — :class:`CBOptions`, :class:`CBReduction`, :func:`reduce`,
  :func:`fixed_interface_modes`, :func:`orthonormalise`; :class:`CraigBamptonError`.
* :mod:`.ladder` — :func:`truncate`, :func:`separated_cut`, :data:`LADDER_GAP`,
  :class:`CBLadder`.
* :mod:`.cache` — :data:`CACHE_VERSION`, :func:`default_cache_dir`, the cache keys (the code
  fingerprint over the package's source files), checksummed ``.npz`` files and the ladder lock.
* :mod:`.build` — :func:`build_flex_body`, :func:`flex_body`, :class:`FlexBuild`.

The names re-exported here are bound once, at import: a test that replaces
:func:`fixed_interface_modes` or :data:`LADDER_GAP` patches the module that looks it up at call
time (:mod:`.reduction`, :mod:`.ladder`), since patching this package would change nothing.
"""

from __future__ import annotations

from coach_rig_ros.structure.craig_bampton.build import FlexBuild, build_flex_body, flex_body
from coach_rig_ros.structure.craig_bampton.cache import CACHE_VERSION, default_cache_dir
from coach_rig_ros.structure.craig_bampton.ladder import (
    LADDER_GAP,
    CBLadder,
    separated_cut,
    truncate,
)
from coach_rig_ros.structure.craig_bampton.reduction import (
    CBOptions,
    CBReduction,
    CraigBamptonError,
    fixed_interface_modes,
    orthonormalise,
    reduce,
)
from coach_rig_ros.structure.flexbody import FlexBody

__all__ = [
    "CACHE_VERSION",
    "LADDER_GAP",
    "CBLadder",
    "CBOptions",
    "CBReduction",
    "CraigBamptonError",
    "FlexBody",
    "FlexBuild",
    "build_flex_body",
    "default_cache_dir",
    "fixed_interface_modes",
    "flex_body",
    "orthonormalise",
    "reduce",
    "separated_cut",
    "truncate",
]
