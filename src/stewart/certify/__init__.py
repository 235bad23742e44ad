"""Rigorous certificates over boxes of poses: outward-rounded enclosures (python-flint arb) of the
model's J, Y and M, force bounds proven over a box, and the constants of Theorem 1.

* :func:`force_bound`: a proven maximum of the row-wise force bound and of (39) over a box
  (:class:`Certificate`); :func:`enclose_box` keeps the gain-free per-leaf enclosures, and
  :func:`certify_gains` certifies a new gain set on them in milliseconds;
* :func:`mass_constants`: proven ``m_bar >= lambda_max(M)`` and ``m_low <= lambda_min(M)``;
  :func:`xi_chi_bound`: a proven upper bound of ``xi_chi`` (see :mod:`.inertia`);
* :func:`certify_scenario`: the certified envelope, a region the motion of the continuous-time
  closed loop (23) provably stays in and the force bound over it (:mod:`.envelope`);
  :class:`DesignRegion` re-evaluates it for new gains in milliseconds.
"""

from .bound import Certificate, certify_gains, enclose_box, force_bound
from .design_region import DesignRegion
from .enclose import BoxEnclosure
from .envelope import Envelope, certify_scenario
from .inertia import MassConstants, XiChiBound, mass_constants, xi_chi_bound

__all__ = ["BoxEnclosure", "Certificate", "DesignRegion", "Envelope", "certify_scenario", "certify_gains",
           "enclose_box", "force_bound", "MassConstants",
           "XiChiBound", "mass_constants", "xi_chi_bound"]
