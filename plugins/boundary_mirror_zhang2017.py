"""Wall particles without a state of their own: the formulation mirrors the fluid across them (Zhang, Hu &
Adams 2017, J. Comput. Phys. 335, section 3.3; Rezavand, Zhang & Hu 2020 in two phases).

The wall and body particles are placed as for any dummy-particle wall (``layers`` rows), but no ``walls`` pass
runs: a formulation that forms the wall state per pair (``riemann`` with ``wall_state = "mirror"``) gives each
fluid particle a mirror image of itself in every wall neighbour. A formulation that reads wall pressures
(``volume``, ``density``) is refused with this boundary (the Scheme checks ``needs_wall_state``).
Contribution: none.
"""

from sphkit.interfaces import BoundaryModel


class MirrorZhang2017(BoundaryModel):
    """Dummy wall particles whose state the formulation forms per pair (no walls pass)."""

    name = "mirror"
    reference = "Zhang, Hu & Adams 2017, J Comput Phys 335; Rezavand, Zhang & Hu 2020"
    provides_wall_state = False

    def make(self, ctx):
        return []
