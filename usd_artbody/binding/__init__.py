"""Skin-skeleton binding (paper section 3), one module per step so a reader can map code to
the paper:

=====================  ========================================================
paper                  module
=====================  ========================================================
3.2 preprocessing      :mod:`.preprocessing` (skeleton array, faceset array)
3.3 segmentation       :mod:`.segmentation` (bounding boxes, eq. 3 calibration)
table 1                :mod:`.candidate_table`
3.3.1 overlapping      :mod:`.overlapping` (eq. 4)
3.3.2 grouping         :mod:`.grouping` (the lost heuristic, redesigned)
3.3.3 connection       :mod:`.connection` (cases 1, 2, 3)
3.3.4 faceset split    :mod:`.split` (bind_flag 10/11/20/21, and a general mode)
3.3.5 binding          :mod:`.bind` (the pipeline) and :mod:`.stage_writer` (USD)
=====================  ========================================================

Beyond the paper (its future work: skin deformation):

=====================  ========================================================
:mod:`.bone_heat`      smooth weights by bone heat (Baran & Popović 2007)
:mod:`.deforming`      which bones deform the skin (detection, patterns)
:mod:`.fit`            does the skeleton fit the skin (warning, strict)
:mod:`.smooth`         the three together for one skin
:mod:`.skinning`       smooth weights API and linear blend skinning
:mod:`.smooth_skin`    smooth skins on a stage posed at a time (for render)
:mod:`.scoring`        scores against artist weights
=====================  ========================================================
"""
