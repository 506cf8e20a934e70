"""Reading data: image sets, videos, and fold splits."""
