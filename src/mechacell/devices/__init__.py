"""The thesis's two piezo devices as parameterised models (plants for ``sim``, LTI objects
for analysis) with the parameter files of the prototypes."""
