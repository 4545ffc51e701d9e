"""Physics of the stage: plant, controllers, motors. Pure functions of a Stage."""
