"""Layer 5, the figures: one module per figure (each draws results into a matplotlib Figure),
the shared style, and the main job (:mod:`ngf_spectral.plotting.reproduce`).
:mod:`ngf_spectral.plotting.figures` gathers every figure's data and drawing functions."""
