"""Export formats, above the pipeline (an export reads the scene as the renderer sees it: its geometry, camera
frame and lights): :mod:`adsref.export.gltf` (``adsref export``, glTF 2.0 out)."""
