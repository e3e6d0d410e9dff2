"""The Drake layer: thin LeafSystems, the MultibodyPlant robot and the wiring of the
closed loop."""
