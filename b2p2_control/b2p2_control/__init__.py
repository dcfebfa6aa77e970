"""B2P2 control nodes: track-tension servo, drivers, teleoperation, stair climber, recorder."""
