"""Physics of the stage, pure functions of a Stage: the model derived once (model.py), the motor
laws (laws.py) and motors (motor.py), the plant and its discretisation (plant.py), controllers,
loops, hover figures, linear steps and feedforward. Imports only ``maglevctl.stage``."""
