"""GLSL sources of the renderer (shipped in the wheel as ``greedy_perspectives.shaders``)."""
