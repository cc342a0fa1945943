<?xml version="1.0" encoding="UTF-8"?>
<!-- A two-lane road, one direction, bending left through a 400 m radius arc (0.3 rad), then straight; 1000 m. -->
<nodes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/nodes_file.xsd">
    <node id="start" x="0.0" y="0.0" type="priority"/>
    <node id="end" x="958.90" y="277.92" type="priority"/>
</nodes>
