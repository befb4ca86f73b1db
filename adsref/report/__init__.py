"""Reports: metrics, image files and HTML pages."""
