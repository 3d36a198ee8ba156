"""The USD boundary: batched authoring and atomic saves, meshes on the stage, the UsdSkel
form, validation, pictures."""
