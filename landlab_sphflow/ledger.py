"""Volume accounting of a run: where every cubic metre is."""
from dataclasses import dataclass


@dataclass
class VolumeBalance:
    """Volumes (m**3) of a run.

    At every step ``initial + entrained == flowing + deposited + outflow``.

    Attributes
    ----------
    initial : float
        Volume released from the source.
    entrained : float
        Volume picked up along the path.
    flowing : float
        Volume of particles in motion.
    deposited : float
        Volume of particles at rest (all remaining particles once an event has ended).
    outflow : float
        Volume that left through open boundaries or the grid edge.

    Examples
    --------
    >>> from landlab_sphflow.ledger import VolumeBalance
    >>> b = VolumeBalance(initial=10.0, flowing=3.0, deposited=6.0, outflow=1.0)
    >>> b.residual, b.relative_error
    (0.0, 0.0)
    """

    initial: float = 0.0
    entrained: float = 0.0
    flowing: float = 0.0
    deposited: float = 0.0
    outflow: float = 0.0

    @property
    def residual(self):
        """initial + entrained - flowing - deposited - outflow."""
        return self.initial + self.entrained - self.flowing - self.deposited - self.outflow

    @property
    def relative_error(self):
        """|residual| relative to the volume put in (0 when nothing was)."""
        total = self.initial + self.entrained
        return abs(self.residual) / total if total > 0 else abs(self.residual)

    def __str__(self):
        return (
            f"initial {self.initial:.6g} + entrained {self.entrained:.6g} = flowing "
            f"{self.flowing:.6g} + deposited {self.deposited:.6g} + outflow "
            f"{self.outflow:.6g} m3 (relative error {self.relative_error:.1e})"
        )
