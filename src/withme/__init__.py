"""withme: real-time focus of attention and with-me-ness for human-robot interaction.

Implements and extends Lemaignan et al., *From Real-time Attention Assessment to
With-me-ness in Human-Robot Interaction* (HRI 2016).
"""

from withme.errors import WithmeError, WithmeWarning

__version__ = "0.1.0"

__all__ = ["WithmeError", "WithmeWarning", "__version__"]
