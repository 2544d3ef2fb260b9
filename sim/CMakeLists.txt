# tbt-sim: Bullet articulated humanoid, servo, skin and IMU models.
