"""Gesturer perception: a multi-view deformable-part-model detector and floor localization.

Pure library code (paper Sec. IV-A): no bus, no simulator, randomness passed in.

- ``features``: HOG-style cell features (OpenCV gradients binned into cells) plus cell colour,
  over a shared image pyramid.
- ``gdt``: the generalized distance transform of Felzenszwalb and Huttenlocher.
- ``model``: versioned model files (root + part filters, deformation costs, threshold).
- ``detector``: dense scoring of every model over one shared pyramid, NMS, best per class.
- ``colour``: the optional colour stage rescoring a class's best proposals (not in the paper).
- ``colour_training``: fitting the colour stage of trained models.
- ``training``: linear-SVM training with latent part placement and hard-negative mining.
- ``localization``: detection box -> 3-D floor position with a covariance.
- ``evaluation``: average precision and localization error for the benchmark.
- ``figures``: a PNG of detections (boxes and scores on camera images).
"""
