<?xml version="1.0" encoding="UTF-8"?>
<!-- A winding two-way road, 1500 m end to end: S-bends of 60 m amplitude every 500 m (the
     tightest radius about 105 m), one lane each way. -->
<nodes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/nodes_file.xsd">
    <node id="west" x="0.0" y="0.0" type="priority"/>
    <node id="east" x="1500.0" y="0.0" type="priority"/>
</nodes>
