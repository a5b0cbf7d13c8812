"""The gesturer's detector training: renders of the known objects (world_sim, pybullet), the
latent-SVM trainer, the colour stage's fit, and the detector's evaluation (AP, localization).
The detector the GA runs is agents/gesturer/perception; this only makes its model files."""
