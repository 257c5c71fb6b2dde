"""The IK's study models (four-bar, P3R: seed 001, §4.3, §6.3.1) in ``roboturb_ik/data``; the
Roboturb's own model lives in roboturb_description.
"""

from __future__ import annotations

from roboturb_description.model import Model, load_model, model_q0

__all__ = ['Model', 'load_study_model', 'model_q0']


def load_study_model(name: str) -> Model:
    """Load a study model by name ('fourbar', 'fourbar_general', 'p3r')."""
    return load_model(name, package='roboturb_ik')
