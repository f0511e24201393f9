"""The two flows of tplfd, under their former name: import from :mod:`tplfd.teach_flow`,
:mod:`tplfd.reproduce_flow`, :mod:`tplfd.teach_config` and :mod:`tplfd.observation`, or from here.

    model, report = teach(demos, TeachConfig())                 # demos: tplfd.demos.DemoSet
    model.save("model.json")
    path, located = reproduce(model, new_image, start=(0.4, 0.0, 0.3))
"""

from tplfd.observation import Observation, image_observation
from tplfd.reproduce_flow import cut_in_limit, localise, reproduce, reproduce_from_poses, tpgmr_path
from tplfd.teach_config import TeachConfig
from tplfd.teach_flow import Progress, TeachReport, teach, teach_from_observations

__all__ = [
    "TeachConfig", "Observation", "image_observation", "Progress", "TeachReport", "teach",
    "teach_from_observations", "localise", "reproduce_from_poses", "tpgmr_path", "cut_in_limit", "reproduce",
]
