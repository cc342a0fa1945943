<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-12T22:29:12.057660+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="two_lane.nod.xml"/>
        <edge-files value="two_lane.edg.xml"/>
    </input>

    <output>
        <output-file value="two_lane.net.xml"/>
    </output>

    <junctions>
        <no-turnarounds value="true"/>
    </junctions>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,1000.00,0.00" origBoundary="0.00,0.00,1000.00,0.00" projParameter="!"/>

    <edge id="road" from="start" to="end" priority="-1">
        <lane id="road_0" index="0" speed="20.00" length="1000.00" width="3.20" shape="0.00,-4.80 1000.00,-4.80"/>
        <lane id="road_1" index="1" speed="20.00" length="1000.00" width="3.20" shape="0.00,-1.60 1000.00,-1.60"/>
    </edge>

    <junction id="end" type="dead_end" x="1000.00" y="0.00" incLanes="road_0 road_1" intLanes="" shape="1000.00,-6.40 1000.00,0.00"/>
    <junction id="start" type="dead_end" x="0.00" y="0.00" incLanes="" intLanes="" shape="0.00,0.00 0.00,-6.40"/>

</net>
