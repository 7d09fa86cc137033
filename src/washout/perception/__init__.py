"""Perception: vestibular models and what the pilot feels in the aircraft and the simulator."""
from .simulator import head_specific_force, simulator_motion
from .vestibular import (AXES, Canal, Otolith, VestibularModel, get_model, reid_nahon,
                         telban_cardullo, young_meiry)

__all__ = ["AXES", "Canal", "Otolith", "VestibularModel", "get_model", "reid_nahon",
           "telban_cardullo", "young_meiry", "head_specific_force", "simulator_motion"]
