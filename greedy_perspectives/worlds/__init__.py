"""Your own world: scenario folders from the map and actor formats robotics people have.

Maps: a height map (``.npy`` or a grayscale image, :mod:`.heightmap`), a ROS ``map_server``
occupancy map (:mod:`.occupancy`) or a mesh (:mod:`.mesh`), all resampled onto the scenario grid by
max-pooling (:mod:`.grid`); or a procedural world (:mod:`.generate`). Actors: recorded tracks
(:mod:`.tracks`) or a crowd (:mod:`.crowd`). :mod:`.build` writes the paper's settings out and
draws the robots' start sets; :mod:`.writer` writes the folder atomically and validates it with
:func:`greedy_perspectives.scenario.load`. :mod:`.experiment` runs the paper's experiment set on
such folders (``reproduce --scenario``). The CLI commands ``scenario new`` and ``scenario generate``
are in :mod:`greedy_perspectives.cli.worlds`; docs/worlds.md is the user's guide.
"""

from .api import ActorSource, MapSource, generate_scenario, new_scenario

__all__ = ["MapSource", "ActorSource", "new_scenario", "generate_scenario"]
