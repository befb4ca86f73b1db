"""Materials: textures and the sRGB colour transfer."""
