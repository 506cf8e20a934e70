"""The artificial dorsal stream: the fixed skeleton, a program run in it, and Itti-Koch."""
