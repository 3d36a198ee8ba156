"""Front ends over the one command registry: the ``artbody`` CLI (more to come)."""
