"""
Glue of the command-line tools: the verbs ``record`` and ``analyze`` and what every CLI shares.

Owns: record and analyze (thin verbs over bag and analysis), parser (usage errors as one line,
exit 2), one_shot_publisher (publish one message and report delivery, as ``ros2 topic pub
--once``), managed_process (a child executable, output captured, always stopped). May import every
other part of quad_msgs_util; nothing imports cli except the tools.
"""
