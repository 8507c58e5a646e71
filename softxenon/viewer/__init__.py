"""The interactive viewer: a GLFW window showing the CPU pipeline's frames (``softxenon view``)."""
