"""The bundled MJCF robot models, installed as the data package ``mjchain.models``."""
