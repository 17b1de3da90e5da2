"""TF without tf2_ros: rigid transforms (``transform``) and a buffer of the frames' tree
(``buffer``), pure numpy; the node side that feeds it from /tf and /tf_static is
``rgg_ros.nodes.tf_listener``."""
