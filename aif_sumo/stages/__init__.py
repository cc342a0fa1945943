"""Pipeline stages: thin commands over the library, each writing under results/<run>/<stage>/."""
