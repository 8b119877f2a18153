"""The interactive viewer: the only package that imports glfw and imgui_bundle.

Modules: :mod:`.state` (application state and actions, no GUI imports),
:mod:`.panels` (imgui panels, functions of the state), :mod:`.imgui_gl`
(moderngl renderer for imgui draw data), :mod:`.window` (glfw window, input,
frame loop), :mod:`.viewer` (``eyeviewer view``).
"""
