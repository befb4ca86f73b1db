"""The render pipeline: geometry -> clip -> setup -> raster -> shade -> resolve (:func:`adsref.pipeline.render.render`)."""
