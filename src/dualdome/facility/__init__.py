"""The facility's fixed description: the 40-ft sphere and the pilot's field of view (``sphere``), where the
projectors sit and their fixed optics (``projectors``), the target image chain's lenses (``lenses``).

Below both the interface computing (``interface``: the central computer's programs that aim the projectors)
and the hardware twin (``hardware``: the drives and the light they actually project); read from
data/projection.toml.
"""
