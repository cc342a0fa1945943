<?xml version="1.0" encoding="UTF-8"?>
<!-- A two-lane road over three edges joined at two junctions, each with a side road coming in. -->
<nodes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/nodes_file.xsd">
    <node id="start" x="0.0" y="0.0" type="priority"/>
    <node id="j1" x="350.0" y="0.0" type="priority"/>
    <node id="j2" x="700.0" y="0.0" type="priority"/>
    <node id="end" x="1050.0" y="0.0" type="priority"/>
    <node id="s1" x="300.0" y="-150.0" type="priority"/>
    <node id="s2" x="650.0" y="-150.0" type="priority"/>
</nodes>
