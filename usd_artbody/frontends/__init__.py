"""Front ends over the one command registry: the ``artbody`` CLI (:mod:`.cli`), edit scripts
(:mod:`.script`), the interactive shell (:mod:`.shell`) and the usdview plugin (``usdview/``,
which imports only inside usdview)."""
