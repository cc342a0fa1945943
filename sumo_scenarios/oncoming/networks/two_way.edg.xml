<?xml version="1.0" encoding="UTF-8"?>
<!-- One lane each way: "road" eastbound (the learner's), "-road" westbound (the oncoming
     traffic's); netconvert's opposites.guess makes them each other's <neigh> lanes, which
     is what lets a car pass through the opposite lane. -->
<edges xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/edges_file.xsd">
    <edge id="road" from="west" to="east" numLanes="1" speed="20.0" width="3.2"/>
    <edge id="-road" from="east" to="west" numLanes="1" speed="20.0" width="3.2"/>
</edges>
