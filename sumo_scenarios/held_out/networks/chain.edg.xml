<?xml version="1.0" encoding="UTF-8"?>
<edges xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/edges_file.xsd">
    <edge id="a" from="start" to="j1" numLanes="2" speed="20.0" width="3.2" priority="2"/>
    <edge id="b" from="j1" to="j2" numLanes="2" speed="20.0" width="3.2" priority="2"/>
    <edge id="c" from="j2" to="end" numLanes="2" speed="20.0" width="3.2" priority="2"/>
    <edge id="side1" from="s1" to="j1" numLanes="1" speed="13.9" width="3.2" priority="1"/>
    <edge id="side2" from="s2" to="j2" numLanes="1" speed="13.9" width="3.2" priority="1"/>
</edges>
