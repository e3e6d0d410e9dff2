"""fwmr-drake: finite-time trajectory tracking of a four-wheeled mecanum robot, on Drake."""
