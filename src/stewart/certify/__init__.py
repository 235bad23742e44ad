"""Rigorous certificates over boxes of poses: outward-rounded enclosures (python-flint arb) of the
model's J, Y and M, force bounds proven over a box, and the constants of Theorem 1.

* :func:`force_bound`: a proven maximum over a box of every force the law can command (the smaller,
  per leaf, of the peak form, which keeps the gravity term's signs, and the row-wise bound), and of
  (39) (:class:`Certificate`); :func:`enclose_box` keeps the gain-free per-leaf enclosures, and
  :func:`certify_gains` certifies a new gain set on them in milliseconds;
* :func:`mass_constants`: proven ``m_bar >= lambda_max(M)`` and ``m_low <= lambda_min(M)``, the
  better of a leaf search and M's structure (:func:`structure_mass_bounds`; over a range of top
  masses, :func:`payload_mass_constants`); :func:`xi_chi_bound`: a proven upper bound of ``xi_chi``;
* :func:`reference_bounds`: proven bounds of a reference's q_d and its derivatives over a window;
* :func:`certify_scenario`: the certified envelope, a tube the motion of the sampled-data loop the
  simulator runs provably stays in over [0, duration], and the force bound over it (:mod:`.envelope`,
  :mod:`.sampled`), with the continuous-time loop's verdict beside it; :class:`DesignRegion`
  re-evaluates the continuous-time chain for new gains in milliseconds.
"""

from .bound import Certificate, certify_gains, enclose_box, force_bound
from .design_region import DesignRegion
from .enclose import BoxEnclosure
from .envelope import Envelope, certify_scenario
from .inertia import MassConstants, XiChiBound, mass_constants, xi_chi_bound
from .reference import reference_bounds
from .structure import payload_mass_constants, structure_mass_bounds

__all__ = ["BoxEnclosure", "Certificate", "DesignRegion", "Envelope", "certify_scenario", "certify_gains",
           "enclose_box", "force_bound", "MassConstants",
           "XiChiBound", "mass_constants", "xi_chi_bound", "reference_bounds", "payload_mass_constants",
           "structure_mass_bounds"]
