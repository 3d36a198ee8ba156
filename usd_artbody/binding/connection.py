"""Connection test (paper 3.3.3): classify every faceset-element link of the table.

- **case 1** one-to-one: the faceset has one element and the element has only that faceset;
- **case 2** several facesets on one element (the face element carries head, eyes, lips...):
  accepted as it is;
- **case 3** one faceset on several elements (a whole arm as one faceset): the faceset must be
  split, one piece per element, since the elements move independently.
"""

from __future__ import annotations

import numpy as np

CASE_NAMES = {1: "one-to-one", 2: "many-to-one", 3: "split"}


def connection_test(table: np.ndarray) -> np.ndarray:
    """Per row, the case (1, 2 or 3); rows without any element get 0."""
    per_row = table.sum(axis=1)
    per_col = table.sum(axis=0)
    cases = np.zeros(len(table), dtype=np.int64)
    for i in range(len(table)):
        if per_row[i] >= 2:
            cases[i] = 3
        elif per_row[i] == 1:
            j = int(np.nonzero(table[i])[0][0])
            cases[i] = 1 if per_col[j] == 1 else 2
    return cases
